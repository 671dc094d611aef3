"""Extensions as a newcomer adds them (docs/model.md, "Where to change what"): a propagation model and a learner,
each registered from here alone and shown to be used by a short simulation."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import ClassVar

import numpy as np

from cosim.appconfig import mode_preset
from cosim.awareness import QTables
from cosim.kernel import KernelConfig
from cosim.learner import LearnerKind
from cosim.learners import LEARNERS
from cosim.learning_config import QLearningConfig
from cosim.runconfig import RunConfig
from cosim.safety import SafetyConfig
from cosim.simulation import assemble, run
from radios.ieee80211p.config import PATHLOSS_MODELS

SIM_TIME_S = 5.0


@dataclass(frozen=True)
class Wall:
    """A path loss that blocks every link: no power arrives at any distance."""

    random: ClassVar[bool] = False

    def gain(self, distance_m: np.ndarray, rng: np.random.Generator | None = None) -> np.ndarray:
        return np.zeros(distance_m.shape)


def _all_80211p_run(scenario_cache: Path, pathloss: str) -> dict:
    comm, app = mode_preset("v2x")
    radio = comm.ieee80211p
    comm = replace(comm, scenario="scenario2", ieee80211p=replace(radio, channel=replace(radio.channel,
                                                                                         pathloss=pathloss)))
    config = RunConfig(kernel=KernelConfig(sim_time_s=SIM_TIME_S), seed=3, comm=comm, app=app)
    return run(config, cache_dir=scenario_cache).metrics


def test_a_registered_path_loss_model_is_the_one_the_radios_use(scenario_cache, monkeypatch):
    monkeypatch.setitem(PATHLOSS_MODELS, "wall", lambda channel: Wall())
    walled = _all_80211p_run(scenario_cache, "wall")
    default = _all_80211p_run(scenario_cache, "tworay")
    delivered = {name: m["accounting"]["application_deliveries"]["direct_80211p"]["delivered"]
                 for name, m in (("walled", walled), ("default", default))}
    assert walled["ieee80211p"]["frames_sent"] > 0  # the vehicles did send
    assert delivered["walled"] == 0 and delivered["default"] > 100, delivered


class KeepSpeed:
    """A learner that always keeps its speed (action 1) and counts what the application asks of it."""

    frozen = False

    def __init__(self, config: QLearningConfig, n_states: int) -> None:
        self.active = np.zeros(0, dtype=bool)
        self.acted = 0
        self.credited: list[np.ndarray] = []  # the actions of every transition it was given to learn

    @property
    def capacity(self) -> int:
        return self.active.size

    def add(self, n: int, rng: np.random.Generator) -> np.ndarray:
        free = np.flatnonzero(~self.active)
        if free.size < n:
            self.active = np.concatenate([self.active, np.zeros(n - free.size, dtype=bool)])
            free = np.flatnonzero(~self.active)
        self.active[free[:n]] = True
        return free[:n]

    def remove(self, slots: np.ndarray) -> None:
        self.active[slots] = False

    def act(self, slots: np.ndarray, states: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        self.acted += slots.size
        return np.ones(slots.size, dtype=np.int64)

    def update(self, slots, states, actions, rewards, next_states, terminal, alpha=None, gamma=None) -> int:
        self.credited.append(np.asarray(actions))
        return int(np.asarray(slots).size)

    def learning_rates(self, slots: np.ndarray) -> np.ndarray:
        return np.zeros(slots.size)

    def discount_factors(self, slots: np.ndarray) -> np.ndarray:
        return np.zeros(slots.size)

    def shared(self, slots: np.ndarray, max_entries: int) -> QTables:
        empty = np.zeros(0, dtype=np.int64)
        return QTables(empty, empty, np.zeros(0), empty)

    def take(self, receivers: np.ndarray, entries: QTables) -> None:
        pass

    def pool(self, slots: np.ndarray) -> None:
        pass

    def save(self, path: Path) -> None:
        raise NotImplementedError("KeepSpeed has no model file")


def test_a_registered_learner_acts_and_learns_for_the_fleet(scenario_cache, monkeypatch):
    made: list[KeepSpeed] = []

    def make(config: QLearningConfig, n_states: int) -> KeepSpeed:
        made.append(KeepSpeed(config, n_states))
        return made[-1]

    monkeypatch.setitem(LEARNERS, "keep", LearnerKind(make))
    comm, app = mode_preset("v2x")
    app = replace(app, learner="keep", safety=SafetyConfig(mode="off"))  # off: SUMO applies the speeds as given
    config = RunConfig(kernel=KernelConfig(sim_time_s=SIM_TIME_S), seed=3, comm=comm, app=app)
    simulation = assemble(config, cache_dir=scenario_cache)
    simulation.kernel.run()
    [learner] = made
    credited = np.concatenate(learner.credited)
    assert learner.acted > 0 and simulation.app.metrics()["q_updates"] == credited.size > 0
    assert (credited == 1).all()  # every transition it learnt from credits the action it chose
    departure = {config.traffic.highway_departure_speed_m_s, config.traffic.departure_speed_m_s}
    assert set(simulation.app.last_update.observation["speed"]) <= departure  # kept: never sped up or slowed
