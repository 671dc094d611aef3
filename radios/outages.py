"""Outage intervals for fault injection (a server or a base station down for a while).

An outage is a half-open interval [start_ns, end_ns) of simulated time. Intervals may be given in a
config up front or added at run time; every question asked of them is answered arithmetically, so
no SimPy event is spent on them.
"""

from __future__ import annotations

import bisect
from collections.abc import Iterable

from radios.config import ConfigError, check_non_negative
from radios.units import s_to_ns


def outage_intervals_ns(field: str, intervals_s: Iterable[tuple[float, float]]) -> list[tuple[int, int]]:
    """Validate (start_s, end_s) pairs (0 <= start < end) and convert them to integer ns."""
    out = []
    for pair in intervals_s:
        if not (isinstance(pair, tuple | list) and len(pair) == 2):
            raise ConfigError(field, pair, "(start_s, end_s) pairs")
        check_non_negative(field, pair[0])
        check_non_negative(field, pair[1])
        if not pair[0] < pair[1]:
            raise ConfigError(field, tuple(pair), "start_s < end_s")
        out.append((s_to_ns(pair[0]), s_to_ns(pair[1])))
    return out


class Outages:
    """A set of [start_ns, end_ns) intervals, kept sorted and merged."""

    def __init__(self, intervals_ns: Iterable[tuple[int, int]] = ()) -> None:
        self._starts: list[int] = []
        self._ends: list[int] = []
        self.any = False  # as bool(self), as a plain attribute for the per-packet checks
        for start, end in intervals_ns:
            self.add(start, end)

    def __bool__(self) -> bool:
        return self.any

    def add(self, start_ns: int, end_ns: int) -> None:
        """Add the outage [start_ns, end_ns), merging it with the ones it touches."""
        if not 0 <= start_ns < end_ns:
            raise ConfigError("outage", (start_ns, end_ns), "0 <= start_ns < end_ns")
        pairs = sorted([*zip(self._starts, self._ends, strict=True), (start_ns, end_ns)])
        merged: list[tuple[int, int]] = []
        for s, e in pairs:
            if merged and s <= merged[-1][1]:
                merged[-1] = (merged[-1][0], max(merged[-1][1], e))
            else:
                merged.append((s, e))
        self._starts = [s for s, _ in merged]
        self._ends = [e for _, e in merged]
        self.any = True

    def down_at(self, t_ns: int) -> bool:
        """True if t_ns falls inside an outage."""
        if not self.any:
            return False
        i = bisect.bisect_right(self._starts, t_ns) - 1
        return i >= 0 and t_ns < self._ends[i]

    def first_down_in(self, t0_ns: int, t1_ns: int) -> int | None:
        """The first instant of [t0_ns, t1_ns] spent in an outage, or None if there is none."""
        if not self.any:
            return None
        i = bisect.bisect_right(self._starts, t0_ns) - 1
        if i >= 0 and t0_ns < self._ends[i]:
            return t0_ns
        if i + 1 < len(self._starts) and self._starts[i + 1] <= t1_ns:
            return self._starts[i + 1]
        return None

    def last_start_at_or_before(self, t_ns: int) -> int | None:
        """The start of the latest outage that began at or before t_ns (None if none did)."""
        i = bisect.bisect_right(self._starts, t_ns) - 1
        return self._starts[i] if i >= 0 else None
