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
from dataclasses import dataclass
from typing import ClassVar, Protocol

import numpy as np

from radios.units import SPEED_OF_LIGHT_M_S

MIN_DISTANCE_M = 1.0


class PropagationModel(Protocol):
    """A factor of the received power: `gain(distance_m, rng)` returns linear gains."""

    random: ClassVar[bool]

    def gain(self, distance_m: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Linear gains for a 1-D array of distances."""
        ...


def wavelength_m(carrier_hz: float) -> float:
    return SPEED_OF_LIGHT_M_S / carrier_hz


def _inverse_power(x: np.ndarray, exponent: float) -> np.ndarray:
    """x ** -exponent, without the general power function for the usual exponent 2."""
    return 1.0 / (x * x) if exponent == 2.0 else x**-exponent


@dataclass(frozen=True)
class FreeSpace:
    """Friis free-space gain (lambda / 4 pi)^2 / d^alpha; alpha = 2 is Friis (1946), other values are
    Veins' SimplePathlossModel."""

    carrier_hz: float
    alpha: float = 2.0
    random: ClassVar[bool] = False

    def gain(self, distance_m: np.ndarray, rng: np.random.Generator | None = None) -> np.ndarray:
        scale = (wavelength_m(self.carrier_hz) / (4.0 * math.pi)) ** 2
        return scale * _inverse_power(np.maximum(distance_m, MIN_DISTANCE_M), self.alpha)


@dataclass(frozen=True)
class LogDistance:
    """Log-distance path loss: ref_loss_db at ref_distance_m, then 10 * exponent dB per decade
    (Rappaport, "Wireless Communications", 2nd ed., eq. 4.68)."""

    exponent: float
    ref_loss_db: float
    ref_distance_m: float = 1.0
    random: ClassVar[bool] = False

    def gain(self, distance_m: np.ndarray, rng: np.random.Generator | None = None) -> np.ndarray:
        ratio = np.maximum(distance_m, self.ref_distance_m) / self.ref_distance_m
        return 10.0 ** (-self.ref_loss_db / 10.0) * _inverse_power(ratio, self.exponent)


@dataclass(frozen=True)
class TwoRayInterference:
    """Two-ray ground reflection with the phase of the reflected ray (Sommer, Joerer, Dressler,
    "On the applicability of two-ray path loss models for vehicular network simulation", IEEE VNC 2012;
    Veins' TwoRayInterferenceModel): gain = (lambda / (4 pi d))^2 |1 + Gamma e^{i phi}|^2 with the
    horizontally polarised reflection coefficient Gamma of a ground of relative permittivity eps_r."""

    carrier_hz: float
    tx_height_m: float
    rx_height_m: float
    permittivity: float
    random: ClassVar[bool] = False

    def gain(self, distance_m: np.ndarray, rng: np.random.Generator | None = None) -> np.ndarray:
        d = np.maximum(distance_m, MIN_DISTANCE_M)
        lam = wavelength_m(self.carrier_hz)
        d_direct = np.hypot(d, self.tx_height_m - self.rx_height_m)
        d_reflected = np.hypot(d, self.tx_height_m + self.rx_height_m)
        sin_theta = (self.tx_height_m + self.rx_height_m) / d_reflected
        root = np.sqrt(self.permittivity - (d / d_reflected) ** 2)
        gamma = (sin_theta - root) / (sin_theta + root)
        phi = 2.0 * math.pi / lam * (d_direct - d_reflected)
        interference = (1.0 + gamma * np.cos(phi)) ** 2 + (gamma * np.sin(phi)) ** 2
        return (lam / (4.0 * math.pi * d)) ** 2 * interference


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
        m = np.where(distance_m < self.NEAR_LIMIT_M, self.NEAR_M, self.FAR_M)
        # Gamma(m, 1/m) as numpy defines it, scale times a standard gamma draw: the same draws, without
        # the cost of broadcasting a second parameter array
        return rng.standard_gamma(m) * (1.0 / m)


@dataclass(frozen=True)
class LogNormalShadowing:
    """Log-normal shadowing: a zero-mean Gaussian of sigma_db added to the loss in dB
    (Rappaport eq. 4.69a)."""

    sigma_db: float
    random: ClassVar[bool] = True

    def gain(self, distance_m: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        return 10.0 ** (rng.standard_normal(distance_m.size) * (self.sigma_db / 10.0))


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
