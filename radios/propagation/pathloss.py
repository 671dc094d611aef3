"""Path-loss models (deterministic: `random = False`): free space, log-distance, two-ray interference."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from radios.propagation.chain import MIN_DISTANCE_M
from radios.units import SPEED_OF_LIGHT_M_S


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
