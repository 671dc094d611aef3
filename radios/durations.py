"""Durations summarised as they come: exact count, sum and extremes, quantiles from fixed fine bins.

A run hands over hundreds of millions of latencies and ages; keeping them to the end took gigabytes. A
`DurationSummary` keeps, for integer nanoseconds, the exact count, sum, minimum and maximum, and a
histogram over fixed log-linear bins (HdrHistogram's layout, Tene 2012): one bin per nanosecond below
1,024 ns, then 1,024 bins per power of two, so a bin's width is 1 ns below 1,024 ns and 2^(e-10) ns in
[2^e, 2^(e+1)) ns, at most 1/1,024 of the values it holds. A bin stands for its midpoint (clamped to the
exact extremes), so an order statistic read from the bins is within half a bin, < 2^-11 (0.049 %) of
its value or 0.5 ns; a quantile, interpolated between two of them as `numpy.percentile` does, is within
2^-11 of the larger one. Durations below one hour need fewer than 33,500 bins (268 kB).
"""

from __future__ import annotations

import numpy as np

from radios.units import NS_PER_MS

SUB_BITS = 10
SUB_BINS = 1 << SUB_BITS  # bins per power of two, and the width-1 ns bins below it
QUANTILE_RELATIVE_ERROR = 2.0 ** -(SUB_BITS + 1)  # half a bin's width over its smallest value
_FOLD_VALUES = 1 << 16  # values gathered before they are binned at once (512 kB at most waiting)


def bin_of(values_ns: np.ndarray) -> np.ndarray:
    """The bin index of each duration (int64 ns, >= 0, below 2^53 so that float64 holds it exactly)."""
    bit_length = np.frexp(values_ns.astype(np.float64))[1].astype(np.int64)  # 0 for 0
    shift = np.maximum(bit_length - (SUB_BITS + 1), 0)
    return shift * SUB_BINS + (values_ns >> shift)


def bin_low_ns(index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The smallest duration of each bin and the bin's width, in ns (the inverse of `bin_of`)."""
    shift = np.maximum(index // SUB_BINS - 1, 0)
    return (index - shift * SUB_BINS) << shift, np.left_shift(1, shift)


class DurationSummary:
    """Streamed count, sum, extremes and quantiles of durations in integer ns; `summary_ms` is the record."""

    def __init__(self) -> None:
        self.count = 0
        self.sum_ns = 0  # a Python int: exact however long the run
        self.min_ns: int | None = None
        self.max_ns: int | None = None
        self._bins = np.zeros(0, np.int64)
        self._waiting: list[np.ndarray] = []
        self._waiting_values = 0

    @classmethod
    def of(cls, values_ns: np.ndarray) -> DurationSummary:
        """The summary of durations known at once."""
        summary = cls()
        summary.add(values_ns)
        return summary

    def add(self, values_ns: np.ndarray) -> None:
        """More durations (ns, >= 0; copied, so the caller may reuse its array)."""
        values = np.asarray(values_ns, dtype=np.int64).ravel()
        if values.size == 0:
            return
        low, high = int(values.min()), int(values.max())
        if low < 0:
            raise ValueError(f"durations must be >= 0 ns, got {low}")
        self.count += values.size
        self.sum_ns += int(values.sum())
        self.min_ns = low if self.min_ns is None else min(self.min_ns, low)
        self.max_ns = high if self.max_ns is None else max(self.max_ns, high)
        self._waiting.append(values.copy())
        self._waiting_values += values.size
        if self._waiting_values >= _FOLD_VALUES:
            self._fold()

    def _fold(self) -> None:
        """Bin the waiting durations."""
        if not self._waiting:
            return
        index = bin_of(np.concatenate(self._waiting))
        self._waiting, self._waiting_values = [], 0
        counts = np.bincount(index)
        if counts.size > self._bins.size:
            self._bins = np.pad(self._bins, (0, counts.size - self._bins.size))
        self._bins[: counts.size] += counts

    def quantile_ns(self, q: float) -> float:
        """The q-quantile (0 <= q <= 1), interpolated between order statistics as `numpy.percentile`'s
        default, each read as its bin's midpoint; within `QUANTILE_RELATIVE_ERROR` (NaN when empty)."""
        if self.count == 0:
            return float("nan")
        self._fold()
        rank = (self.count - 1) * q
        below = int(np.floor(rank))
        at = self._order_statistics_ns(np.array([below, min(below + 1, self.count - 1)]))
        return float(at[0] + (rank - below) * (at[1] - at[0]))

    def _order_statistics_ns(self, ranks: np.ndarray) -> np.ndarray:
        """The values of the given 0-based ranks, each its bin's midpoint within the exact extremes."""
        index = np.searchsorted(np.cumsum(self._bins), ranks, side="right")
        low, width = bin_low_ns(index)
        return np.clip(low + (width - 1) / 2, self.min_ns, self.max_ns)

    def summary_ms(self) -> dict[str, float]:
        """Count, mean, median and 95th percentile, in ms (the run record's figures)."""
        if self.count == 0:
            return {"count": 0, "mean_ms": float("nan"), "p50_ms": float("nan"), "p95_ms": float("nan")}
        return {"count": self.count, "mean_ms": self.sum_ns / self.count / NS_PER_MS,
                "p50_ms": self.quantile_ns(0.5) / NS_PER_MS, "p95_ms": self.quantile_ns(0.95) / NS_PER_MS}
