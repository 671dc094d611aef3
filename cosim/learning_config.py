"""Hyper-parameters of a fleet's learners (Algorithm 1): exploration, learning rates, discount factors, prior.

Every learner kind (`cosim.learner`) is made from these; the tabular Q-learner (`cosim.qlearning`) reads
them all.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from radios.config import ConfigError, check_int, check_range


@dataclass(frozen=True)
class QLearningConfig:
    """Hyper-parameters of every agent; ranges are (low, high) of a uniform draw per agent."""

    n_actions: int = 3  # 0 decelerate, 1 keep speed, 2 accelerate
    alpha_range: tuple[float, float] = (0.1, 0.5)
    gamma_range: tuple[float, float] = (0.8, 0.99)
    alpha_decay_updates: float = 2000.0  # alpha halves after this many updates; inf = constant
    epsilon_start: float = 0.2  # vehicles live ~600 updates: a higher start spends their life exploring
    epsilon_end: float = 0.05
    epsilon_decay: float = 0.999  # multiplicative, per update of the agent
    frozen: bool = False  # greedy actions, no learning (evaluation of a trained prior)
    initial_q: float = 0.0  # every entry of a fresh table without prior; > 0 is optimistic (Sutton & Barto, 2.6)
    prior_path: str | None = None  # .npz from `save_q_table`: the Q-table fresh agents start from

    def __post_init__(self) -> None:
        check_int("n_actions", self.n_actions, low=2)
        _check_pair("alpha_range", self.alpha_range, 0.0, 1.0, low_open=True)
        _check_pair("gamma_range", self.gamma_range, 0.0, 1.0)
        d = self.alpha_decay_updates
        if isinstance(d, bool) or not isinstance(d, int | float) or not d > 0:
            raise ConfigError("alpha_decay_updates", d, "a number > 0 (inf for no decay)")
        check_range("epsilon_start", self.epsilon_start, 0.0, 1.0)
        check_range("epsilon_end", self.epsilon_end, 0.0, float(self.epsilon_start))
        check_range("epsilon_decay", self.epsilon_decay, 0.0, 1.0)
        if self.epsilon_decay == 0.0:
            raise ConfigError("epsilon_decay", self.epsilon_decay, "a number in (0, 1]")
        if not isinstance(self.frozen, bool):
            raise ConfigError("frozen", self.frozen, "True or False")
        check_range("initial_q", self.initial_q, -1e6, 1e6)
        if self.prior_path is not None and (not isinstance(self.prior_path, str) or not self.prior_path):
            raise ConfigError("prior_path", self.prior_path, "None or a path to a .npz Q-table")


def _check_pair(field: str, pair: object, low: float, high: float, *, low_open: bool = False) -> None:
    accepted = f"(low, high) with {low:g} {'<' if low_open else '<='} low <= high <= {high:g}"
    if not isinstance(pair, tuple | list) or len(pair) != 2:
        raise ConfigError(field, pair, accepted)
    lo, hi = pair
    for v in (lo, hi):
        if isinstance(v, bool) or not isinstance(v, int | float) or math.isnan(v):
            raise ConfigError(field, pair, accepted)
    if not (lo > low if low_open else lo >= low) or not lo <= hi <= high:
        raise ConfigError(field, pair, accepted)
