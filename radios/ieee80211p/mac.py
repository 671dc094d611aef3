"""EDCA MAC for broadcast (IEEE 802.11-2016, 10.22.2): four queues per node and their channel access.

For every node and access category: a bounded FIFO queue, a contention window and a backoff counter.
A frame arriving at an idle counter and a medium idle for at least AIFS[AC] goes on air at once;
otherwise a backoff is drawn uniformly in [0, CW] and counted down (see `backoff`). Broadcast frames
are never acknowledged nor retried, so CW returns to CWmin after every transmission, and a
post-transmission backoff is drawn. When counters of several ACs of one node reach 0 at the same
boundary, the highest AC transmits and the others behave as after a collision (10.22.2.4): CW doubles
(up to CWmax) and a new backoff is drawn. Only counting counters are looked at when the medium turns
busy somewhere, so the cost per frame follows the number of contending nodes, not of nodes.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable

import numpy as np

from radios.ieee80211p import constants as k
from radios.ieee80211p.backoff import carry_over, due_ns
from radios.ieee80211p.cca import BusyChange, CarrierSense
from radios.ieee80211p.config import MacConfig
from radios.ieee80211p.draws import DrawAhead
from radios.ieee80211p.frames import AccessCategory, Frame, Reason

FOREVER_NS = np.iinfo(np.int64).max // 4
_ON_AIR = FOREVER_NS  # due time of a counter restarted by a transmission, until the frame is registered


class Counter:
    """One access category of one node."""

    __slots__ = ("ac", "aifs_ns", "cw", "cw_max", "cw_min", "due_ns", "gap_start_ns", "queue", "slots_left")

    def __init__(self, ac: int) -> None:
        aifsn, self.cw_min, self.cw_max = k.EDCA_PARAMETERS[ac]
        self.ac = ac
        self.aifs_ns = k.SIFS_NS + aifsn * k.SLOT_NS
        self.cw = self.cw_min
        self.queue: deque[Frame] = deque()
        self.slots_left = 0
        self.gap_start_ns = 0  # the idle period the counter counts in
        self.due_ns: int | None = None  # when the counter reaches 0; None: not counting


class Edca:
    """Queues and channel access of every station (a node on the medium, by its index)."""

    def __init__(self, config: MacConfig, n_stations: int, rng: DrawAhead, sensing: CarrierSense) -> None:
        self.capacity = config.queue_length
        self.rng = rng
        self.sensing = sensing
        #: how a backoff is drawn from a contention window; a test may put fixed backoffs in its place
        self.draw_backoff: Callable[[int], int] = self.uniform_backoff
        self._counters: list[list[Counter]] = [[] for _ in range(n_stations)]
        self._active: list[list[Counter]] = [[] for _ in range(n_stations)]  # the counting counters
        self.counting = np.zeros(n_stations, bool)  # some counter of the node is counting
        self._ready: dict[tuple[int, int], int] = {}  # (station, ac) -> due time, counters with a queued frame
        self._restarted: set[int] = set()  # nodes with counters restarted by a transmission, not timed yet

    def reset(self, station: int) -> list[Frame]:
        """Fresh queues and counters for a node; returns the frames that were queued."""
        dropped = [f for c in self._counters[station] for f in c.queue]
        self._counters[station] = [Counter(ac) for ac in AccessCategory]
        self._active[station] = []
        self._restarted.discard(station)
        for ac in AccessCategory:
            self._ready.pop((station, ac), None)
        self.counting[station] = False
        return dropped

    def enqueue(self, station: int, frame: Frame, now_ns: int) -> tuple[Frame, Reason] | None:
        """Queue a frame (in place of a queued one with the same replace key); returns a dropped frame."""
        c = self._counters[station][frame.ac]
        if frame.replace_key is not None:
            for i, old in enumerate(c.queue):
                if old.replace_key == frame.replace_key:
                    c.queue[i] = frame
                    return old, Reason.REPLACED
        if len(c.queue) >= self.capacity:
            return frame, Reason.QUEUE_FULL
        c.queue.append(frame)
        if c.due_ns is None or (len(c.queue) == 1 and c.due_ns <= now_ns):  # idle, or post-backoff over
            self._count(station, c)
            busy, idle_since = self.sensing.state_at(station, now_ns)
            if not busy and now_ns - idle_since >= c.aifs_ns:
                c.slots_left, c.gap_start_ns, c.due_ns = 0, idle_since, now_ns
            else:
                c.slots_left = self.draw_backoff(c.cw)
                c.gap_start_ns = now_ns if busy else idle_since
                busy_start, busy_end = self.sensing.period(station)
                c.due_ns = due_ns(c.gap_start_ns, c.slots_left, busy_start, busy_end, c.aifs_ns, k.SLOT_NS)
        self._settle(station, c, now_ns)
        return None

    def on_busy(self, change: BusyChange, now_ns: int) -> None:
        """The medium turned busy at these nodes (carrier sense has their new busy summary): retime the
        counters counting there."""
        at = self.counting[change.nodes]
        if not at.any():  # no counter counts there
            return
        counting = change.nodes[at]
        opened, old_start, old_end = change.opened[at], change.old_start_ns[at], change.old_end_ns[at]
        new_start, new_end = self.sensing.periods(counting)
        # a counter can change only where a period opened, the period moved, or a transmission restarted it
        todo = opened | (new_start != old_start) | (new_end != old_end)
        for station in self._restarted:
            todo |= counting == station
        changes = (a[todo].tolist() for a in (counting, opened, old_start, old_end, new_start, new_end))
        for station, opens, *periods in zip(*changes, strict=True):
            self._update(station, now_ns, opens, *periods)

    def refresh(self, nodes: np.ndarray, now_ns: int) -> None:
        """Recompute the counters of these nodes after their busy summary changed."""
        for station in nodes[self.counting[nodes]].tolist():
            period = self.sensing.period(station)
            self._update(station, now_ns, False, *period, *period)

    def _update(self, station: int, now_ns: int, opened: bool, old_start: int, old_end: int, busy_start: int,
                busy_end: int) -> None:
        """Time the node's counting counters from its new busy summary; when a new busy period opened,
        first count the previous one (old_start, old_end) in, as the summary no longer holds it."""
        self._restarted.discard(station)
        for c in self._active[station][:]:
            if opened:
                if not c.queue and c.due_ns <= now_ns:  # post-backoff over before the new period
                    self._finish(station, c)
                    continue
                c.gap_start_ns, c.slots_left = carry_over(c.gap_start_ns, c.slots_left, old_start, old_end,
                                                          c.aifs_ns, k.SLOT_NS)
            c.due_ns = due_ns(c.gap_start_ns, c.slots_left, busy_start, busy_end, c.aifs_ns, k.SLOT_NS)
            self._settle(station, c, now_ns)

    def _settle(self, station: int, c: Counter, now_ns: int) -> None:
        """File a counting counter: ready (queued frame), finished (post-backoff over) or counting."""
        if c.queue:
            c.due_ns = max(c.due_ns, now_ns)
            self._ready[station, c.ac] = c.due_ns
        elif c.due_ns <= now_ns:
            self._finish(station, c)
        else:
            self._ready.pop((station, c.ac), None)

    def _finish(self, station: int, c: Counter) -> None:
        c.due_ns, c.slots_left = None, 0
        self._ready.pop((station, c.ac), None)
        self._active[station].remove(c)
        self.counting[station] = bool(self._active[station])

    def _count(self, station: int, c: Counter) -> None:
        """The counter starts counting."""
        if c.due_ns is None:
            self._active[station].append(c)
            self.counting[station] = True

    def queued(self) -> int:
        """How many frames wait in the queues of every node (at the end of a run: never sent)."""
        return sum(len(c.queue) for counters in self._counters for c in counters)

    def next_due_ns(self) -> int:
        """When the next queued frame's counter reaches 0 (FOREVER_NS if none)."""
        return min(self._ready.values(), default=FOREVER_NS)

    def due_now(self, station: int, ac: int, now_ns: int) -> bool:
        """Whether the node's counter for this access category has a frame to send now."""
        return self._ready.get((station, ac)) == now_ns

    def due_stations(self, now_ns: int) -> list[int]:
        """Nodes with a queued frame whose counter reaches 0 now, in station order."""
        return sorted({station for (station, _), due in self._ready.items() if due == now_ns})

    def begin_transmission(self, station: int, now_ns: int) -> Frame:
        """Resolve the node's internal contention and take the winning frame off its queue. The node's
        counters restart from now; the caller registers the transmission with on_busy, which times them."""
        contenders = [c for c in self._counters[station] if c.queue and c.due_ns == now_ns]
        winner = contenders[-1]
        for c in contenders[:-1]:  # internal collision: as after an unsuccessful attempt
            c.cw = min(2 * c.cw + 1, c.cw_max)
            self._restart(station, c, now_ns)
        frame = winner.queue.popleft()
        winner.cw = winner.cw_min  # broadcast: no acknowledgement, no retry
        self._restart(station, winner, now_ns)
        return frame

    def uniform_backoff(self, cw: int) -> int:
        """A backoff uniform in [0, cw] slots (10.22.2.2)."""
        return int(self.rng.uniform() * (cw + 1))

    def _restart(self, station: int, c: Counter, now_ns: int) -> None:
        self._count(station, c)
        self._restarted.add(station)
        c.slots_left = self.draw_backoff(c.cw)
        c.gap_start_ns = now_ns  # the node is busy from now: it transmits
        c.due_ns = _ON_AIR
        self._ready.pop((station, c.ac), None)

    def grow(self, n_stations: int) -> None:
        self._counters.extend([] for _ in range(n_stations - len(self._counters)))
        self._active.extend([] for _ in range(n_stations - len(self._active)))
        self.counting = np.pad(self.counting, (0, n_stations - self.counting.size))
