"""One cell's link in one direction: per-UE buffers, TTI-by-TTI RB scheduling and HARQ.

A packet (`Sdu`) is submitted with the first TTI it may be scheduled in (uplink: after SR, grant and
n + 4; downlink: the TTI after it reaches the eNB). The engine has no events of its own: the network's
one TTI handler calls `run_tti(n)` on every link, which says whether it needs TTI n + 1. In a TTI the
scheduler orders the backlogged UEs, each gets the RBs its whole buffer needs (a BSR-exact grant)
until the RBs left after HARQ retransmissions run out, and a transport block's HARQ fate is drawn at
once: its retransmissions reserve the same RBs 8, 16, ... TTIs later (synchronous non-adaptive HARQ,
TS 36.321 §5.4.2), and it is decoded at the end of its last attempt. When the last segment of a packet
is scheduled its fate is known: the owner's `on_sent` receives it with `done_tti` and `decoded_ns`
(decoded at the start of that TTI), `retx` and `lost`.

Drops: the PDCP discard timer (TS 36.323 §5.4) for a packet none of whose segments was sent (RLC
discards only those, TS 36.322 §5.3), checked when its UE comes up in the scheduling order and
recorded at the instant the timer expired; a base station outage drops the whole backlog; `drop_ue`
drops a departing UE's packets.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Hashable

from radios.lte.constants import HARQ_RTT_TTIS, TTI_NS
from radios.lte.harq import HarqDraws
from radios.lte.phy import rbs_needed, tb_payload_bytes
from radios.lte.scheduler import ProportionalFair, RoundRobin
from radios.outages import Outages
from radios.outcomes import Outcome


class Sdu:
    """A packet on one link: its sender's tag, UE, cell, size on air and HARQ-resolved fate."""

    __slots__ = ("cell", "created_ns", "decoded_ns", "done_tti", "left", "lost", "retx", "size", "tag", "ue")

    def __init__(self, tag: object, ue: Hashable, cell: int, size: int, created_ns: int) -> None:
        self.tag = tag
        self.ue = ue
        self.cell = cell
        self.size = size
        self.left = size
        self.created_ns = created_ns
        self.done_tti = 0
        self.decoded_ns = 0  # done_tti in ns, once the last segment is scheduled
        self.retx = 0
        self.lost = False


class _Queue(deque):
    """One UE's packets on a link in arrival order; `left`: the bytes they have left to send."""

    __slots__ = ("left",)

    def __init__(self) -> None:
        super().__init__()
        self.left = 0


class LinkEngine:
    """The scheduling of one cell and direction, a TTI at a time; UEs expose `bits_per_rb[direction]`."""

    def __init__(self, direction: int, n_rb: int, harq: HarqDraws,
                 scheduler: RoundRobin | ProportionalFair, outages: Outages, discard_ns: int | None,
                 on_sent: Callable[[Sdu], None], on_dropped: Callable[[Sdu, int, Outcome], None]) -> None:
        self._dir = direction
        self._n_rb = n_rb
        self._harq = harq
        self._scheduler = scheduler
        self._outages = outages
        self._discard_ns = discard_ns
        self._on_sent = on_sent
        self._on_dropped = on_dropped
        self._pending: dict[int, list[Sdu]] = {}
        self._backlog: dict[Hashable, _Queue] = {}
        ring = HARQ_RTT_TTIS * (harq.lost - 1) + 1
        self._ring = ring
        self._res_tti = [-1] * ring
        self._res_rb = [0] * ring

    def submit(self, sdu: Sdu, tti: int) -> None:
        """Queue `sdu` for scheduling from TTI `tti` on (a TTI not simulated yet)."""
        self._pending.setdefault(tti, []).append(sdu)

    def drop_ue(self, ue: Hashable, t_ns: int) -> None:
        """Drop every packet of a departing UE (reason: UE removed)."""
        dropped = list(self._backlog.pop(ue, ()))
        for tti, waiting in self._pending.items():
            mine = [s for s in waiting if s.ue is ue]
            if mine:
                self._pending[tti] = [s for s in waiting if s.ue is not ue]
                dropped.extend(mine)
        for sdu in dropped:
            self._on_dropped(sdu, t_ns, Outcome.UE_REMOVED)
        self._scheduler.forget(ue)

    def expire(self, now_ns: int) -> None:
        """Apply the discard timer to every queued packet now (before the records are read). A UE left
        with an empty queue keeps its place in the backlog until the scheduler next visits it, as it would
        have without this call: reading the records changes nothing in the run."""
        if self._discard_ns is None:
            return
        for queue in self._backlog.values():
            self._discard_expired(queue, now_ns)

    def _discard_expired(self, queue: _Queue, now_ns: int) -> None:
        """Drop from `queue` (in place) the unsent packets whose discard timer has run out."""
        if not queue:
            return
        limit = now_ns - self._discard_ns  # type: ignore[operator]
        # packets of a UE are queued in arrival order, so the oldest unsent one is the first or second
        head = queue[0]
        oldest = head if head.left == head.size or len(queue) == 1 else queue[1]
        if oldest.created_ns <= limit and oldest.left == oldest.size:
            self._drop_expired(queue, limit)

    def _drop_expired(self, queue: _Queue, limit: int) -> None:
        """Drop the unsent packets of `queue` created at or before `limit` (the discard timer's)."""
        kept = [s for s in queue if s.created_ns > limit or s.left != s.size]
        for sdu in queue:
            if sdu.created_ns <= limit and sdu.left == sdu.size:
                queue.left -= sdu.left
                self._on_dropped(sdu, sdu.created_ns + self._discard_ns, Outcome.DISCARDED)  # type: ignore[operator]
        queue.clear()
        queue.extend(kept)

    def run_tti(self, n: int) -> bool:
        """TTI n: queue the packets schedulable from n, then drop (outage) or schedule the backlog.
        Returns whether some UE still has data after it (the link needs TTI n + 1)."""
        backlog = self._backlog
        for sdu in self._pending.pop(n, ()):
            queue = backlog.get(sdu.ue)
            if queue is None:
                queue = backlog[sdu.ue] = _Queue()
            queue.append(sdu)
            queue.left += sdu.left
        if not backlog:
            return False
        now = n * TTI_NS
        outages = self._outages
        if outages.down_at(now):
            for queue in backlog.values():
                for sdu in queue:
                    t_down = outages.first_down_in(sdu.created_ns, now)
                    self._on_dropped(sdu, now if t_down is None else t_down, Outcome.BASE_STATION_DOWN)
            backlog.clear()
            return False
        slot = n % self._ring
        free = self._n_rb - (self._res_rb[slot] if self._res_tti[slot] == n else 0)
        if free > 0:
            self._serve(n, free)
        return bool(backlog)

    def _rate_of(self, ue: Hashable) -> int:
        return ue.bits_per_rb[self._dir]  # type: ignore[attr-defined]

    def _serve(self, n: int, free: int) -> None:
        """Hand out the `free` RBs of TTI n in scheduler order."""
        now_ns = n * TTI_NS
        served: list[Hashable] = []
        emptied: list[Hashable] = []
        for ue in self._scheduler.order(self._backlog, self._rate_of, n):
            queue = self._backlog[ue]
            if self._discard_ns is not None:
                self._discard_expired(queue, now_ns)
                if not queue:
                    emptied.append(ue)
                    continue
            bits = self._rate_of(ue)
            rbs = min(rbs_needed(queue.left, bits), free)
            cap = tb_payload_bytes(rbs, bits)
            if cap == 0:
                continue
            free -= rbs
            k = self._harq.next()
            lost = k == self._harq.lost
            retx = k - 1 if lost else k
            self._reserve(n, retx, rbs)
            self._fill(queue, cap, n + HARQ_RTT_TTIS * retx + 1, retx, lost)
            self._scheduler.served(ue, rbs * bits, n)
            (served if queue else emptied).append(ue)
            if not free:
                break
        for ue in emptied:
            del self._backlog[ue]
        if self._scheduler.rotates:
            for ue in served:
                self._backlog[ue] = self._backlog.pop(ue)

    def _fill(self, queue: _Queue, cap: int, done: int, retx: int, lost: bool) -> None:
        """Fill a transport block of `cap` bytes from the head of `queue` (decoded at the start of TTI
        `done`); each packet whose last byte it carries is sent."""
        while queue and cap:
            sdu = queue[0]
            take = min(sdu.left, cap)
            sdu.left -= take
            queue.left -= take
            cap -= take
            sdu.done_tti = max(sdu.done_tti, done)
            sdu.retx = max(sdu.retx, retx)
            sdu.lost = sdu.lost or lost
            if sdu.left:
                break
            queue.popleft()
            sdu.decoded_ns = sdu.done_tti * TTI_NS
            self._on_sent(sdu)

    def _reserve(self, n: int, retx: int, rbs: int) -> None:
        """Reserve `rbs` RBs for each of the `retx` retransmissions of a transport block sent in TTI n."""
        for j in range(1, retx + 1):
            tti = n + HARQ_RTT_TTIS * j
            slot = tti % self._ring
            if self._res_tti[slot] != tti:
                self._res_tti[slot] = tti
                self._res_rb[slot] = 0
            self._res_rb[slot] += rbs
