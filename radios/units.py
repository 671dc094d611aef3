"""Time and power units shared by the kernel and the radios.

Time inside the kernel and the radios is an integer number of nanoseconds;
floats appear only at the edges (configuration, plots).
"""

from __future__ import annotations

import numpy as np

NS_PER_US = 1_000
NS_PER_MS = 1_000_000
NS_PER_S = 1_000_000_000
SPEED_OF_LIGHT_M_S = 299_792_458.0


def s_to_ns(seconds: float) -> int:
    """Seconds (float, at the edges) to integer nanoseconds, rounded to the nearest ns."""
    return round(seconds * NS_PER_S)


def ns_to_s(ns: int) -> float:
    """Integer nanoseconds to float seconds, for reports and plots only."""
    return ns / NS_PER_S


def dbm_to_mw(dbm: float | np.ndarray) -> float | np.ndarray:
    """Power in dBm to milliwatts."""
    return 10.0 ** (np.asarray(dbm) / 10.0)


def mw_to_dbm(mw: float | np.ndarray) -> float | np.ndarray:
    """Power in milliwatts to dBm (-inf for zero)."""
    with np.errstate(divide="ignore"):
        return 10.0 * np.log10(mw)
