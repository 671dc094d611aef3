"""The learner's face: what Algorithm 1 (act, update) and Algorithm 2 (federation) ask of a fleet's agents.

Agents live in integer slots (handed out by `add`, returned by `remove`); every method works on many slots
at once, vectorised. The tabular Q-learner (`cosim.qlearning.FleetQLearner`) is one implementation; a DQN
or a policy trained elsewhere is one more class and one entry in `cosim.learners.LEARNERS`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from cosim.awareness import QTables
from cosim.learning_config import QLearningConfig


class Learner(Protocol):
    """The agents of one run, by slot."""

    @property
    def capacity(self) -> int:
        """Slots allocated: every slot id is below it (it may grow at `add`)."""
        ...

    @property
    def frozen(self) -> bool:
        """Greedy and not learning (the evaluation of a trained model): `update` does nothing."""
        ...

    def add(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """Slots of `n` fresh agents (drawing their own parameters from `rng`)."""
        ...

    def remove(self, slots: np.ndarray) -> None:
        """Free the slots of agents that left (arrived or collided)."""
        ...

    def act(self, slots: np.ndarray, states: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """One action per agent (0 decelerate, 1 keep speed, 2 accelerate) in its state."""
        ...

    def update(self, slots: np.ndarray, states: np.ndarray, actions: np.ndarray, rewards: np.ndarray,
               next_states: np.ndarray, terminal: np.ndarray | bool, alpha: np.ndarray | None = None,
               gamma: np.ndarray | None = None) -> int:
        """Learn one transition per agent (`alpha`/`gamma`: Algorithm 2's federated values in place of the
        agents' own); the number of agents that learnt (0 when frozen)."""
        ...

    def learning_rates(self, slots: np.ndarray) -> np.ndarray:
        """Each agent's current learning rate (what its message carries for Algorithm 2)."""
        ...

    def discount_factors(self, slots: np.ndarray) -> np.ndarray:
        """Each agent's discount factor (what its message carries for Algorithm 2)."""
        ...

    def shared(self, slots: np.ndarray, max_entries: int) -> QTables:
        """What each agent shares of its model in its message (`qtable` federation): row j of the entries is
        slot `slots[j]`, at most `max_entries` entries each."""
        ...

    def take(self, receivers: np.ndarray, entries: QTables) -> None:
        """Fold received model entries into the receivers' models: entry j came in the message received by
        slot `receivers[entries.row[j]]`."""
        ...

    def pool(self, slots: np.ndarray) -> None:
        """Give every agent of `slots` what they learnt together (federation over an ideal channel)."""
        ...

    def save(self, path: Path) -> None:
        """Write what the whole run learnt as a model file a later run can start from."""
        ...


@dataclass(frozen=True)
class LearnerKind:
    """How to make one kind of learner and read its model files (None: it has none)."""

    make: Callable[[QLearningConfig, int], Learner]  # (hyper-parameters, number of states) -> learner
    model_states: Callable[[Path], int] | None = None  # states of a model file; OSError/ValueError if not one
    accumulate: Callable[[Path, Path], None] | None = None  # fold the model so far into an episode's model
