"""The learner registry: names resolve to kinds, a bad name is refused naming the field, a name is taken once."""

from __future__ import annotations

import pytest

from cosim.appconfig import AppConfig
from cosim.learner import LearnerKind
from cosim.learners import DEFAULT_LEARNER, LEARNERS, learner_kind, register_learner
from cosim.learning_config import QLearningConfig
from cosim.qlearning import FleetQLearner
from radios.config import ConfigError


def test_the_default_learner_is_the_tabular_q_learner() -> None:
    assert AppConfig().learner == DEFAULT_LEARNER == "tabular"
    learner = learner_kind(DEFAULT_LEARNER).make(QLearningConfig(frozen=True), 5)
    assert isinstance(learner, FleetQLearner) and learner.n_states == 5 and learner.frozen


def test_an_unknown_learner_is_refused_naming_the_field() -> None:
    with pytest.raises(ConfigError) as err:
        AppConfig(learner="dqn")
    assert err.value.field == "learner" and "tabular" in str(err.value)


def test_a_name_is_registered_once(monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(ValueError, match="exists already"):
        register_learner(DEFAULT_LEARNER, LearnerKind(FleetQLearner))
    monkeypatch.setattr("cosim.learners.LEARNERS", dict(LEARNERS))  # the registration below ends with the test
    register_learner("other", LearnerKind(FleetQLearner))
    assert AppConfig(learner="other").learner == "other"
