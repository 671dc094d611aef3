"""Configuration errors and the small validators every frozen config uses.

`ConfigError` lives in the bottom layer so that every package (radios, cosim,
scenarios, experiments) raises the same exception; the command lines turn it
into a one-line message and exit status 2.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Collection, Sequence

import numpy as np

#: The longest time a config may hold, in seconds (31.7 years): far inside the int64 nanoseconds of the kernel
#: and the radios (9.2e9 s), so that times and sums of times never overflow.
MAX_TIME_S = 1e9
#: The shortest time a config may hold, in seconds: shorter ones round to (near) zero nanoseconds.
MIN_TIME_S = 1e-6


class ConfigError(ValueError):
    """A configuration value is out of range: names the field, the value and what is accepted."""

    def __init__(self, field: str, value: object, accepted: str) -> None:
        self.field = field
        self.value = value
        self.accepted = accepted
        super().__init__(f"{field}={value!r} is invalid: expected {accepted}")


def _number(field: str, value: object) -> float:
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | float | np.integer | np.floating) \
            or math.isnan(value):
        raise ConfigError(field, value, "a number")
    return float(value)


def check_positive(field: str, value: object) -> None:
    """Require a finite number > 0."""
    v = _number(field, value)
    if not (v > 0 and math.isfinite(v)):
        raise ConfigError(field, value, "a finite number > 0")


def check_non_negative(field: str, value: object) -> None:
    """Require a finite number >= 0."""
    v = _number(field, value)
    if not (v >= 0 and math.isfinite(v)):
        raise ConfigError(field, value, "a finite number >= 0")


def check_range(field: str, value: object, low: float, high: float) -> None:
    """Require low <= value <= high."""
    v = _number(field, value)
    if not low <= v <= high:
        raise ConfigError(field, value, f"a number in [{low:g}, {high:g}]")


def check_time_s(field: str, value: object, low: float = MIN_TIME_S, high: float = MAX_TIME_S) -> None:
    """Require a time in seconds in [low, high], by default [1 us, 1e9 s] (which integer nanoseconds hold)."""
    v = _number(field, value)
    if not low <= v <= high:
        raise ConfigError(field, value, f"a time in [{low:g}, {high:g}] s")


def check_finite(field: str, value: object) -> None:
    """Require a finite number."""
    if not math.isfinite(_number(field, value)):
        raise ConfigError(field, value, "a finite number")


def check_int(field: str, value: object, low: int = 0) -> None:
    """Require an integer >= low."""
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise ConfigError(field, value, f"an integer >= {low}")


def check_choice(field: str, value: object, choices: Collection[object]) -> None:
    """Require one of a fixed set of values."""
    if value not in choices:
        raise ConfigError(field, value, "one of " + ", ".join(map(str, choices)))


def check_increasing(field: str, values: Sequence[float]) -> None:
    """Require a non-empty, strictly increasing sequence of finite numbers."""
    nums = [_number(field, v) for v in values]
    if not nums or not all(map(math.isfinite, nums)) or any(b <= a for a, b in itertools.pairwise(nums)):
        raise ConfigError(field, tuple(values), "a non-empty strictly increasing sequence")
