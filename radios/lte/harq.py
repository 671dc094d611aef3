"""HARQ outcome of a transport block: how many retransmissions it needs, or lost after the last.

Each transmission fails independently with probability `bler`; a failed one is retransmitted
`HARQ_RTT_TTIS` later (TS 36.321 §5.4.2), at most `max_retx` times. So the number of retransmissions
k of a delivered block follows the truncated geometric law P(k) = (1 - p) p^k, k = 0..max_retx, and
the block is lost with probability p^(max_retx + 1). Outcomes are drawn in blocks with numpy to keep
the per-transport-block cost to one list pop.
"""

from __future__ import annotations

import numpy as np

_BLOCK = 4096


class HarqDraws:
    """A stream of per-transport-block outcomes: k = 0..max_retx retransmissions, max_retx + 1 = lost."""

    def __init__(self, rng: np.random.Generator, bler: float, max_retx: int) -> None:
        self._rng = rng
        self._bler = bler
        self._max_retx = max_retx
        self._stock: list[int] = []
        self.lost = max_retx + 1  # what `next()` returns for a block that exhausted its retransmissions

    def next(self) -> int:
        """The outcome of the next transport block."""
        if not self._stock:
            failed = self._rng.random((_BLOCK, self._max_retx + 1)) < self._bler
            k = np.where(failed.all(axis=1), self._max_retx + 1, np.argmin(failed, axis=1))
            self._stock = k[::-1].tolist()
        return self._stock.pop()


def mean_retx_delivered(bler: float, max_retx: int) -> float:
    """E[k | delivered] under the truncated geometric law."""
    weights = [(1 - bler) * bler**k for k in range(max_retx + 1)]
    total = sum(weights)
    return sum(k * w for k, w in enumerate(weights)) / total if total else 0.0
