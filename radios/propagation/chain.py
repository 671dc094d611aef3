"""Propagation models: one small class per model, composed as an ordered chain of linear power gains.

Every model maps ground distances (metres, a numpy array over the receivers of one transmission) to
linear gains. Deterministic models (`random = False`) ignore the generator; random ones (fading,
shadowing) are unit-mean or zero-median, so the chain's `median_gain` (deterministic models only)
is what decides the interference range. Distances below 1 m are taken as 1 m: these far-field models
do not hold closer than that (Veins' SimplePathlossModel does the same).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import ClassVar, Protocol

import numpy as np

MIN_DISTANCE_M = 1.0


class PropagationModel(Protocol):
    """A factor of the received power: `gain(distance_m, rng)` returns linear gains."""

    random: ClassVar[bool]

    def gain(self, distance_m: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Linear gains for a 1-D array of distances."""
        ...


class Chain:
    """An ordered product of propagation models; the received power never exceeds the transmitted power.

    The deterministic factors (`median_gain`) depend on the geometry only, so a caller may keep them while
    positions do not change and draw the random factors (`random_gain`) afresh for every transmission.
    """

    def __init__(self, models: Sequence[PropagationModel]) -> None:
        self.models = tuple(models)
        self._fixed = tuple(m for m in self.models if not m.random)
        self._random = tuple(m for m in self.models if m.random)

    def gain(self, distance_m: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Linear gains for one transmission: median gains times fresh random factors, capped at 1."""
        return self.apply_random(self.median_gain(distance_m), distance_m, rng, 1.0)

    def median_gain(self, distance_m: np.ndarray) -> np.ndarray:
        """The product of the deterministic factors (the median gain: random factors are unit-mean or
        zero-median in dB)."""
        total = np.ones_like(distance_m, dtype=float)
        for model in self._fixed:
            total = total * model.gain(distance_m, None)
        return np.minimum(total, 1.0)

    def apply_random(self, median: np.ndarray, distance_m: np.ndarray, rng: np.random.Generator,
                     ceiling: float) -> np.ndarray:
        """Median values (gains, or received powers) times one draw of every random factor, capped at
        `ceiling` (1 for gains; the transmitted power for received powers)."""
        if not self._random:
            return median
        total = median
        for model in self._random:
            total = total * model.gain(distance_m, rng)
        return np.minimum(total, ceiling)

    @property
    def has_random(self) -> bool:
        return bool(self._random)

    def random_groups(self, distance_m: np.ndarray) -> np.ndarray:
        """Per distance, the group whose random factors are identically distributed there (-1: no random
        factor), so that factors can be drawn ahead by group (`random_factors`)."""
        if not self._random:
            return np.full(distance_m.shape, -1, np.int64)
        return np.max([m.group_of(distance_m) for m in self._random], axis=0)

    def random_factors(self, group: int, n: int, rng: np.random.Generator) -> np.ndarray:
        """n independent draws of the product of the random factors at distances of this group."""
        total = np.ones(n)
        for model in self._random:
            total = total * model.factors(group, n, rng)
        return total

    def range_m(self, tx_power_dbm: float, threshold_dbm: float, limit_m: float) -> float:
        """The largest distance up to limit_m at which the median received power is at or above
        threshold_dbm, found on a logarithmic grid of 0.1 % steps and rounded up to the next step."""
        grid = np.geomspace(MIN_DISTANCE_M, limit_m, int(math.log(limit_m) / math.log1p(1e-3)) + 2)
        with np.errstate(divide="ignore"):
            power_dbm = tx_power_dbm + 10.0 * np.log10(self.median_gain(grid))
        above = np.flatnonzero(power_dbm >= threshold_dbm)
        if above.size == 0:
            return MIN_DISTANCE_M
        return float(grid[min(above[-1] + 1, grid.size - 1)])
