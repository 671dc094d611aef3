"""Learner kinds by name (`AppConfig.learner`): the tabular Q-learner is the default; a new kind is one entry."""

from __future__ import annotations

from cosim.learner import LearnerKind
from cosim.qlearning import FleetQLearner
from cosim.qtable_file import accumulate_models, model_states
from radios.config import check_choice

DEFAULT_LEARNER = "tabular"
#: Name -> kind. Add one with `register_learner` before the configs that name it are built.
LEARNERS: dict[str, LearnerKind] = {
    DEFAULT_LEARNER: LearnerKind(FleetQLearner, model_states=model_states, accumulate=accumulate_models),
}


def register_learner(name: str, kind: LearnerKind) -> None:
    """Make `kind` available as `AppConfig(learner=name)`; a name is registered once."""
    if name in LEARNERS:
        raise ValueError(f"register_learner: a learner named {name!r} exists already")
    LEARNERS[name] = kind


def learner_kind(name: str) -> LearnerKind:
    """The kind registered as `name`; ConfigError (field ``learner``) for any other name."""
    check_choice("learner", name, LEARNERS)
    return LEARNERS[name]
