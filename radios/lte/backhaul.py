"""The eNB <-> edge server link: a fixed one-way delay plus a jitter drawn per packet.

Jitter laws: none, uniform in [0, jitter), exponential with mean jitter. Draws are made in numpy
blocks and rounded to integer ns.
"""

from __future__ import annotations

import numpy as np

from radios.units import NS_PER_MS

_BLOCK = 4096


def mean_delay_ms(delay_ms: float, jitter: str, jitter_ms: float) -> float:
    """The mean one-way delay of a backhaul configured like `Backhaul`."""
    return delay_ms + {"none": 0.0, "uniform": 0.5, "exponential": 1.0}[jitter] * jitter_ms


class Backhaul:
    """One-way delays of successive packets over the backhaul, in integer ns."""

    def __init__(self, rng: np.random.Generator, delay_ms: float, jitter: str, jitter_ms: float) -> None:
        self._rng = rng
        self._delay_ns = round(delay_ms * NS_PER_MS)
        self._jitter = jitter if jitter_ms > 0 else "none"
        self._jitter_ns = jitter_ms * NS_PER_MS
        self._stock: list[int] = []

    def next(self) -> int:
        """The one-way delay of the next packet."""
        if self._stock:
            return self._stock.pop()
        if self._jitter == "none":
            return self._delay_ns
        if self._jitter == "uniform":
            draws = self._rng.random(_BLOCK) * self._jitter_ns
        else:
            draws = self._rng.exponential(self._jitter_ns, _BLOCK)
        self._stock = (self._delay_ns + np.rint(draws).astype(np.int64))[::-1].tolist()
        return self._stock.pop()
