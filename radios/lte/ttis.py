"""Which TTIs run when: the TTIs with work, run in a plain loop up to the present, not as SimPy events.

A TTI's work (`run_tti(n)`, the network's) only depends on what was sent, moved or removed before its
start, so TTIs need not run at their own instant: every call from outside (a send, a move, a removal, a
read of the records) first runs, in order, every due TTI that starts before `env.now`, and SimPy owns
time through one wake-up per window of `WINDOW_TTIS` TTIs while anything is due, which does the same
1 ns before the window's end (so a `run(until=...)` to the window's end has run all of its TTIs).
An action at the very instant a TTI starts comes before it, as it does when SimPy runs the vehicle's
event first. Inside the loop `now_ns` is the running TTI's start, so what an endpoint or a callback does
from there (a push from a delivery callback) happens at that TTI's instant, exactly as before.
"""

from __future__ import annotations

import heapq
from collections.abc import Callable

import simpy

from radios.lte.constants import TTI_NS

#: TTIs between SimPy wake-ups (one SUMO step of 100 ms): how far the loop may lag behind `env.now`.
WINDOW_TTIS = 100


class TtiLoop:
    """The due TTIs of one network, run in order by `sync()` and by one SimPy wake-up per window."""

    def __init__(self, env: simpy.Environment, run_tti: Callable[[int], None]) -> None:
        self.env = env
        self._run_tti = run_tti
        self._due: list[int] = []  # a heap of the TTIs with work, each once
        self._queued: set[int] = set()
        self._running: int | None = None  # the TTI being run, if inside the loop
        self._wake_ns: int | None = None

    @property
    def now_ns(self) -> int:
        """The current instant: the running TTI's start inside the loop, else `env.now`."""
        return self.env.now if self._running is None else self._running * TTI_NS

    def due(self, tti: int) -> None:
        """TTI `tti` has work (the running one, e.g. a push from a delivery callback, does it anyway)."""
        if tti not in self._queued and tti != self._running:
            self._queued.add(tti)
            heapq.heappush(self._due, tti)
            if self._running is None:
                self._wake()

    def sync(self) -> int:
        """Run every due TTI that starts before `env.now` (nothing inside the loop); return `now_ns`."""
        if self._running is not None:
            return self._running * TTI_NS
        if self._due and self._due[0] * TTI_NS < self.env.now:
            self._run_before(self.env.now)
        return self.env.now

    def _run_before(self, end_ns: int) -> None:
        """Run, in order, the due TTIs that start before `end_ns`, then have SimPy wake for the next."""
        due = self._due
        while due and due[0] * TTI_NS < end_ns:
            n = heapq.heappop(due)
            self._queued.discard(n)
            self._running = n
            self._run_tti(n)
        self._running = None
        self._wake()

    def _wake(self) -> None:
        """Have SimPy wake the loop just before the end of the first due TTI's window (if not already)."""
        if self._due and self._wake_ns is None:
            self._wake_ns = (self._due[0] // WINDOW_TTIS + 1) * WINDOW_TTIS * TTI_NS - 1
            self.env.timeout(self._wake_ns - self.env.now).callbacks.append(self._on_wake)

    def _on_wake(self, _event: simpy.Event) -> None:
        self._wake_ns = None
        self._run_before(self.env.now)
