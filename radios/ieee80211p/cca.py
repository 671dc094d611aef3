"""Clear channel assessment: when the medium is busy at each node (17.3.10.6).

A node senses the medium busy while it transmits, while it is locked on a frame, or while the total
received energy is at or above the CCA threshold. The MAC works from a summary per node, updated with a
few array operations per frame: the latest busy period [busy_start, busy_end), the start of the idle
period before it, and the busy time of the periods already over. Idle gaps that are still in the future
when they are learnt of are shorter than the spread of propagation delays across the interference range,
so shorter than the shortest AIFS: no backoff slot can elapse and no frame can start in them, and the
summary merges them into the busy period. The summary is thereby exact for channel access, and the busy
time counts those sub-AIFS gaps (a few microseconds at most) as busy.

`busy_profile` is an exact sweep of the signal table (sorted change times and the state after each);
it serves the rare cases the summary cannot follow alone: signals individually below the threshold
whose sum is not, and a busy interval still to come that is withdrawn.
"""

from __future__ import annotations

from typing import NamedTuple, Protocol

import numpy as np

from radios.ieee80211p.signals import LOCKING, SignalTable

NEVER_NS = np.iinfo(np.int64).min // 4  # "before anything", safe to add durations to
_MAX_NS = np.iinfo(np.int64).max
Intervals = tuple[np.ndarray, np.ndarray, np.ndarray]  # nodes, start_ns, end_ns


class BusyChange(NamedTuple):
    """Where the medium turned busy for a new frame: the nodes, whether a new busy period opened at each
    (else the frame merged into the latest one), and each node's latest period before the change."""

    nodes: np.ndarray
    opened: np.ndarray
    old_start_ns: np.ndarray
    old_end_ns: np.ndarray


class CarrierSense(Protocol):
    """What the MAC reads of carrier sense (it never writes it)."""

    def state_at(self, station: int, now_ns: int) -> tuple[bool, int]: ...

    def period(self, station: int) -> tuple[int, int]: ...

    def periods(self, nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...


class ChannelSensing:
    """Per-node busy summary for the MAC and busy-time accounting; exact sweeps for the rare cases."""

    def __init__(self, table: SignalTable, cca_threshold_mw: float) -> None:
        self.table = table
        self.threshold_mw = cca_threshold_mw
        n = table.n_stations
        self.idle_before = np.full(n, NEVER_NS)  # start of the idle period before the latest busy one
        self.busy_start = np.full(n, NEVER_NS)  # the latest busy period
        self.busy_end = np.full(n, NEVER_NS)
        self.past_busy_ns = np.zeros(n, np.int64)  # busy time of the periods before the latest

    def add(self, nodes: np.ndarray, start_ns: np.ndarray, end_ns: np.ndarray, now_ns: int) -> np.ndarray:
        """Merge busy intervals (one per node, starting at or after now) into the summary; one at a node
        whose latest period ended before now opens a new period, and the old one's duration is accounted
        (a period ending now merges: the gap to the interval lies in the future). Returns where a new
        period opened."""
        old_end = self.busy_end[nodes]
        opens = old_end < now_ns
        stations, ended = nodes[opens], old_end[opens]
        self.past_busy_ns[stations] += ended - self.busy_start[stations]
        self.idle_before[stations] = ended
        self.busy_start[stations] = start_ns[opens]
        self.busy_end[stations] = end_ns[opens]
        merge = ~opens
        stations = nodes[merge]
        self.busy_start[stations] = np.minimum(self.busy_start[stations], start_ns[merge])
        self.busy_end[stations] = np.maximum(old_end[merge], end_ns[merge])
        return opens

    def mark_busy(self, nodes: np.ndarray, start_ns: np.ndarray, end_ns: np.ndarray, now_ns: int) -> BusyChange:
        """`add` these intervals, saying what changed."""
        old_start, old_end = self.periods(nodes)
        return BusyChange(nodes, self.add(nodes, start_ns, end_ns, now_ns), old_start, old_end)

    def periods(self, nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The latest busy period (start, end) of each of these nodes."""
        return self.busy_start[nodes], self.busy_end[nodes]

    def period(self, station: int) -> tuple[int, int]:
        """The node's latest busy period (start, end)."""
        return self.busy_start.item(station), self.busy_end.item(station)

    def made_busy(self, row: int, sender: int, rx: np.ndarray, arrival_ns: np.ndarray, airtime_ns: int,
                  power_mw: np.ndarray, locks: np.ndarray, now_ns: int) -> Intervals:
        """Where a frame going on air now makes the medium busy, as (nodes, start, end): at the sender for
        its airtime; at each receiver for the frame's duration there if it locks on it (indices `locks`
        into rx) or the frame alone reaches the threshold; and at receivers where it only adds to other
        signals below the threshold, whatever an exact sweep finds from now on."""
        strong = power_mw >= self.threshold_mw
        strong[locks] = True
        busy = strong.nonzero()[0]
        nodes, start = np.empty(busy.size + 1, np.int64), np.empty(busy.size + 1, np.int64)
        nodes[:-1], nodes[-1] = rx[busy], sender
        start[:-1], start[-1] = arrival_ns[busy], now_ns
        end = start + airtime_ns
        others = self.table.tx[row].overlapping
        weak = (~strong).nonzero()[0] if others else ()
        if len(weak) == 0:
            return nodes, start, end
        ix = np.ix_(others, rx[weak])
        p = self.table.power_mw[ix]
        faint = (self.table.status[ix] < LOCKING) & (p < self.threshold_mw)
        summed = rx[weak[power_mw[weak] + np.where(faint, p, 0.0).sum(axis=0) >= self.threshold_mw]]
        if summed.size == 0:
            return nodes, start, end
        energy_start, energy_end = self.ahead(summed, now_ns)
        busy = energy_end > now_ns
        return (np.concatenate((nodes, summed[busy])), np.concatenate((start, energy_start[busy])),
                np.concatenate((end, energy_end[busy])))

    def state_at(self, station: int, now_ns: int) -> tuple[bool, int]:
        """(busy now, start of the current idle period) at one node."""
        busy_start, busy_end = self.period(station)
        if now_ns >= busy_end:
            return False, busy_end
        if now_ns >= busy_start:
            return True, now_ns
        return False, self.idle_before.item(station)

    def busy_ns(self, station: int, now_ns: int) -> int:
        """Busy time the node has sensed up to now."""
        busy_start, busy_end = self.period(station)
        current = min(busy_end, now_ns) - busy_start if busy_start <= now_ns else 0
        return self.past_busy_ns.item(station) + current

    def start(self, station: int) -> None:
        """A node joins: idle, nothing accounted."""
        self.idle_before[station] = self.busy_start[station] = self.busy_end[station] = NEVER_NS
        self.past_busy_ns[station] = 0

    def ahead(self, nodes: np.ndarray, now_ns: int) -> tuple[np.ndarray, np.ndarray]:
        """From an exact sweep: per node, the busy time from now on as one interval [start, end)
        (start = now if busy now; end = NEVER_NS where the medium stays idle)."""
        times, busy = self.busy_profile(nodes)
        if times.shape[1] == 0:
            return np.full(nodes.size, now_ns), np.full(nodes.size, NEVER_NS)
        was_busy = np.hstack((np.zeros((nodes.size, 1), bool), busy[:, :-1]))
        future = times > now_ns
        passed = np.count_nonzero(~future, axis=1)
        busy_now = busy[np.arange(nodes.size), np.maximum(passed - 1, 0)] & (passed > 0)
        first = np.where(future & busy & ~was_busy, times, _MAX_NS).min(axis=1)
        end = np.where(future & was_busy & ~busy, times, NEVER_NS).max(axis=1)
        return np.where(busy_now, now_ns, first), end

    def retract(self, nodes: np.ndarray, now_ns: int) -> None:
        """Recompute the latest busy period of these nodes after a busy interval still to come was
        withdrawn (a lock taken over by an earlier frame, a reception cancelled by a transmission)."""
        start, end = self.ahead(nodes, now_ns)
        pending = self.busy_start[nodes] > now_ns
        self.busy_start[nodes[pending]] = start[pending]
        self.busy_end[nodes] = end

    def busy_profile(self, stations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(times, busy), both (len(stations), events): change times sorted per node (ends before starts
        at equal times, intervals being half-open) and the busy state just after each change."""
        t = self.table
        rows = t.rows()
        arrival = t.arrival_ns[rows][:, stations].T
        power = t.power_mw[rows][:, stations].T
        locking = (t.status[rows][:, stations] >= LOCKING).T.astype(np.int8)
        key = np.hstack((2 * arrival + 1, 2 * (arrival + t.airtime_ns[rows])))
        order = key.argsort(axis=1, kind="stable")
        flat = (order + np.arange(0, key.size, key.shape[1])[:, None]).ravel()
        times = (key.ravel()[flat] >> 1).reshape(key.shape)
        energy = np.hstack((power, -power)).ravel()[flat].reshape(key.shape).cumsum(axis=1)
        locks = np.hstack((locking, -locking)).ravel()[flat].reshape(key.shape).cumsum(axis=1)
        return times, (locks > 0) | (energy >= self.threshold_mw)

    def grow(self, n_stations: int) -> None:
        extra = n_stations - self.busy_end.size
        for name in ("idle_before", "busy_start", "busy_end"):
            setattr(self, name, np.pad(getattr(self, name), (0, extra), constant_values=NEVER_NS))
        self.past_busy_ns = np.pad(self.past_busy_ns, (0, extra))
