"""Random propagation factors (`random = True`), unit-mean or zero-median in dB: Nakagami-m fading and
log-normal shadowing."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np


@dataclass(frozen=True)
class NakagamiFading:
    """Mean-preserving Nakagami-m fading: the faded power is Gamma(m, P/m) (Nakagami 1960). With
    `m_by_distance`, m = 1.5 below 80 m and 0.75 beyond (Veins' NakagamiFading defaults)."""

    m: float = 1.0
    m_by_distance: bool = False
    random: ClassVar[bool] = True
    NEAR_M: ClassVar[float] = 1.5
    FAR_M: ClassVar[float] = 0.75
    NEAR_LIMIT_M: ClassVar[float] = 80.0

    def gain(self, distance_m: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        if not self.m_by_distance:
            return rng.gamma(self.m, 1.0 / self.m, distance_m.size)
        # each distance group drawn with its scalar m (one call per group): the same Gamma(m, 1/m) law per
        # receiver as an array of m, at a fraction of the cost of numpy's per-element shape parameter
        near = distance_m < self.NEAR_LIMIT_M
        gains = np.empty(distance_m.size)
        for group, m in ((near, self.NEAR_M), (~near, self.FAR_M)):
            gains[group] = rng.standard_gamma(m, np.count_nonzero(group)) * (1.0 / m)
        return gains

    def group_of(self, distance_m: np.ndarray) -> np.ndarray:
        """0 where m is the near (or only) one, 1 beyond NEAR_LIMIT_M with `m_by_distance`."""
        far = distance_m >= self.NEAR_LIMIT_M if self.m_by_distance else np.zeros(distance_m.shape, bool)
        return far.astype(np.int64)

    def factors(self, group: int, n: int, rng: np.random.Generator) -> np.ndarray:
        """n gains at distances of this group: Gamma(m, 1/m) with that group's scalar m."""
        m = (self.NEAR_M, self.FAR_M)[group] if self.m_by_distance else self.m
        return rng.standard_gamma(m, n) * (1.0 / m)


@dataclass(frozen=True)
class LogNormalShadowing:
    """Log-normal shadowing: a zero-mean Gaussian of sigma_db added to the loss in dB
    (Rappaport eq. 4.69a)."""

    sigma_db: float
    random: ClassVar[bool] = True

    def gain(self, distance_m: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        return self.factors(0, distance_m.size, rng)

    def group_of(self, distance_m: np.ndarray) -> np.ndarray:
        """One group: the same law at every distance."""
        return np.zeros(distance_m.shape, np.int64)

    def factors(self, group: int, n: int, rng: np.random.Generator) -> np.ndarray:
        return 10.0 ** (rng.standard_normal(n) * (self.sigma_db / 10.0))
