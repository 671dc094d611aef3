"""MAC schedulers: the order in which backlogged UEs get the RBs of a TTI.

The link engine walks the order a scheduler gives and hands each UE the RBs its buffer needs until
the TTI's RBs run out (the last one served may get fewer: its buffer is then segmented).
- Round robin: least recently served first. The backlog is an insertion-ordered dict, so the ring is
  the dict itself and serving a UE moves it to the back: O(UEs served) per TTI.
- Proportional fair (Jalali et al., VTC 2000; Holma & Toskala): the largest ratio of achievable rate to
  exponentially averaged served rate first, vectorised with numpy over the backlogged UEs; the average
  decays lazily, R <- beta^dt R, with beta = 1 - 1/window.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Iterable

import numpy as np


class RoundRobin:
    """Least recently served first."""

    rotates = True  # the engine moves each served UE to the back of the backlog

    def order(self, backlog: dict, rate_of: Callable[[Hashable], int], n: int) -> Iterable[Hashable]:
        """The backlog in ring order (rates unused)."""
        return backlog

    def served(self, ue: Hashable, bits: int, n: int) -> None:
        """Nothing to remember: the engine rotates the ring."""

    def forget(self, ue: Hashable) -> None:
        """Nothing kept per UE."""


class ProportionalFair:
    """Achievable rate over averaged served rate, largest first."""

    rotates = False

    def __init__(self, window_ttis: int) -> None:
        self._beta = 1.0 - 1.0 / window_ttis
        self._avg: dict[Hashable, tuple[float, int]] = {}

    def order(self, backlog: dict, rate_of: Callable[[Hashable], int], n: int) -> Iterable[Hashable]:
        """Backlogged UEs by decreasing rate / average (ties: backlog order)."""
        ues = list(backlog)
        if len(ues) < 2:
            return ues
        state = [self._avg.get(ue, (0.0, n)) for ue in ues]
        avg = np.array([s[0] for s in state]) * self._beta ** (n - np.array([s[1] for s in state]))
        metric = np.array([rate_of(ue) for ue in ues], dtype=float) / np.maximum(avg, 1e-9)
        return [ues[i] for i in np.argsort(-metric, kind="stable")]

    def served(self, ue: Hashable, bits: int, n: int) -> None:
        """Fold the bits served in TTI n into the UE's average."""
        avg, since = self._avg.get(ue, (0.0, n))
        avg *= self._beta ** (n - since)
        self._avg[ue] = (self._beta * avg + (1.0 - self._beta) * bits, n + 1)

    def forget(self, ue: Hashable) -> None:
        """Drop a departed UE's average."""
        self._avg.pop(ue, None)


def make_scheduler(name: str, pf_window_ttis: int) -> RoundRobin | ProportionalFair:
    """The scheduler a config names."""
    return RoundRobin() if name == "round-robin" else ProportionalFair(pf_window_ttis)
