"""One cell's link in one direction: per-UE buffers, TTI-by-TTI RB scheduling and HARQ.

A packet (`Sdu`) is submitted with the first TTI it may be scheduled in (uplink: after SR, grant and
n + 4; downlink: the TTI after it reaches the eNB). A TTI is simulated only when some UE has data:
each TTI is one SimPy timeout that re-arms itself while the backlog is not empty, never an event per
TTI per UE. In a TTI the scheduler orders the backlogged UEs, each gets the RBs its whole buffer needs
(a BSR-exact grant) until the RBs left after HARQ retransmissions run out, and a transport block's
HARQ fate is drawn at once: its retransmissions reserve the same RBs 8, 16, ... TTIs later
(synchronous non-adaptive HARQ, TS 36.321 §5.4.2), and it is decoded at the end of its last attempt.
When the last segment of a packet is scheduled its fate is known: the owner's `on_sent` receives it
with `done_tti` (decoded at the start of that TTI), `retx` and `lost`.

Drops: the PDCP discard timer (TS 36.323 §5.4) for a packet none of whose segments was sent (RLC
discards only those, TS 36.322 §5.3), checked when its UE comes up in the scheduling order and
recorded at the instant the timer expired; a base
station outage drops the whole backlog; `drop_ue` drops a departing UE's packets.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Hashable

import simpy

from radios.lte.constants import HARQ_RTT_TTIS, TB_CRC_BITS, TTI_NS
from radios.lte.harq import HarqDraws
from radios.lte.scheduler import ProportionalFair, RoundRobin
from radios.outages import Outages
from radios.outcomes import Outcome


class Sdu:
    """A packet on one link: its owner's record id, UE, cell, size on air and HARQ-resolved fate."""

    __slots__ = ("cell", "created_ns", "data", "done_tti", "left", "lost", "rec", "retx", "size", "ue")

    def __init__(self, rec: int, ue: Hashable, cell: int, size: int, created_ns: int, data: object) -> None:
        self.rec = rec
        self.ue = ue
        self.cell = cell
        self.size = size
        self.left = size
        self.created_ns = created_ns
        self.data = data
        self.done_tti = 0
        self.retx = 0
        self.lost = False


class _Queue(deque):
    """One UE's packets on a link in arrival order; `left`: the bytes they have left to send (set by
    whoever creates the queue: deque's own constructor is kept, it is on the hot path)."""

    __slots__ = ("left",)
    left: int


class LinkEngine:
    """The TTI loop of one cell and direction; UEs expose `bits_per_rb[direction]`."""

    def __init__(self, env: simpy.Environment, direction: int, n_rb: int, harq: HarqDraws,
                 scheduler: RoundRobin | ProportionalFair, outages: Outages, discard_ns: int | None,
                 on_sent: Callable[[Sdu], None], on_dropped: Callable[[Sdu, int, Outcome], None]) -> None:
        self._env = env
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
        self._ticks: set[int] = set()
        self._last_tti = -1
        ring = HARQ_RTT_TTIS * (harq.lost - 1) + 1
        self._ring = ring
        self._res_tti = [-1] * ring
        self._res_rb = [0] * ring
        self._needs_served = scheduler.needs_served
        self._on_tick = self._tick  # one bound method for every tick's callback

    def submit(self, sdu: Sdu, tti: int, now_ns: int) -> None:
        """Queue `sdu` for scheduling from TTI `tti` on (or the next TTI not yet simulated); `now_ns` is
        the current time."""
        if tti <= self._last_tti:
            tti = self._last_tti + 1
        waiting = self._pending.get(tti)
        if waiting is None:
            self._pending[tti] = [sdu]
            if tti not in self._ticks:  # one tick per TTI, made by its first packet
                self._ticks.add(tti)
                self._env.timeout(tti * TTI_NS - now_ns).callbacks.append(self._on_tick)
        else:
            waiting.append(sdu)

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
        """Apply the discard timer to every queued packet now (before the records are read)."""
        if self._discard_ns is None:
            return
        for ue in list(self._backlog):
            if not self._discard_expired(self._backlog[ue], now_ns):
                del self._backlog[ue]

    def _discard_expired(self, queue: _Queue, now_ns: int) -> _Queue:
        """Drop from `queue` (in place) the unsent packets whose discard timer has run out."""
        limit = now_ns - self._discard_ns  # type: ignore[operator]
        # packets of a UE are queued in arrival order, so the oldest unsent one is the first or second
        head = queue[0]
        oldest = head if head.left == head.size or len(queue) == 1 else queue[1]
        if oldest.created_ns <= limit and oldest.left == oldest.size:
            self._drop_expired(queue, limit)
        return queue

    def _drop_expired(self, queue: _Queue, limit: int) -> None:
        """Drop the unsent packets of `queue` created at or before `limit` (the discard timer's)."""
        kept = [s for s in queue if s.created_ns > limit or s.left != s.size]
        for sdu in queue:
            if sdu.created_ns <= limit and sdu.left == sdu.size:
                queue.left -= sdu.left
                self._on_dropped(sdu, sdu.created_ns + self._discard_ns, Outcome.DISCARDED)  # type: ignore[operator]
        queue.clear()
        queue.extend(kept)

    def _tick(self, _event: simpy.Event) -> None:
        n = self._env.now // TTI_NS
        ticks = self._ticks
        ticks.discard(n)
        self._last_tti = n
        backlog = self._backlog
        arrivals = self._pending.pop(n, None)
        if arrivals:
            for sdu in arrivals:
                queue = backlog.get(sdu.ue)
                if queue is None:
                    queue = backlog[sdu.ue] = _Queue((sdu,))
                    queue.left = sdu.left
                else:
                    queue.append(sdu)
                    queue.left += sdu.left
        if not backlog:
            return
        now = n * TTI_NS
        outages = self._outages
        if outages.any and outages.down_at(now):
            for queue in backlog.values():
                for sdu in queue:
                    t_down = outages.first_down_in(sdu.created_ns, now)
                    self._on_dropped(sdu, now if t_down is None else t_down, Outcome.BASE_STATION_DOWN)
            backlog.clear()
            return
        slot = n % self._ring
        free = self._n_rb - (self._res_rb[slot] if self._res_tti[slot] == n else 0)
        if free > 0:
            self._serve(n, free)
        if backlog and n + 1 not in ticks:  # data left: the next TTI too
            ticks.add(n + 1)
            self._env.timeout(TTI_NS).callbacks.append(self._on_tick)

    def _rate_of(self, ue: Hashable) -> int:
        return ue.bits_per_rb[self._dir]  # type: ignore[attr-defined]

    def _serve(self, n: int, free: int) -> None:
        """Hand out the `free` RBs of TTI n in scheduler order."""
        backlog = self._backlog
        direction = self._dir
        limit = None if self._discard_ns is None else n * TTI_NS - self._discard_ns
        harq = self._harq
        lost_k = harq.lost
        scheduler = self._scheduler
        on_sent = self._on_sent
        served: list[Hashable] = []
        emptied: list[Hashable] = []
        for ue in scheduler.order(backlog, self._rate_of, n):
            queue = backlog[ue]
            if limit is not None:  # the discard timer, as _discard_expired
                head = queue[0]
                oldest = head if head.left == head.size or len(queue) == 1 else queue[1]
                if oldest.created_ns <= limit and oldest.left == oldest.size:
                    self._drop_expired(queue, limit)
                    if not queue:
                        emptied.append(ue)
                        continue
            bits = ue.bits_per_rb[direction]
            need = -(-(queue.left * 8 + TB_CRC_BITS) // bits)  # phy.rbs_needed(queue.left, bits)
            give = need if need < free else free
            cap = (give * bits - TB_CRC_BITS) // 8  # phy.tb_payload_bytes(give, bits), unless negative
            if cap <= 0:
                continue
            free -= give
            k = harq.next()
            lost = k == lost_k
            retx = k - 1 if lost else k
            if retx:
                self._reserve(n, retx, give)
            done = n + HARQ_RTT_TTIS * retx + 1
            if give == need:  # the block carries the whole buffer: every packet is sent
                for sdu in queue:
                    sdu.left = 0
                    if done > sdu.done_tti:
                        sdu.done_tti = done
                    if retx > sdu.retx:
                        sdu.retx = retx
                    if lost:
                        sdu.lost = True
                    on_sent(sdu)
                queue.clear()
                queue.left = 0
            else:
                self._segment(queue, cap, done, retx, lost)
            if self._needs_served:
                scheduler.served(ue, give * bits, n)
            (served if queue else emptied).append(ue)
            if not free:
                break
        for ue in emptied:
            del backlog[ue]
        if scheduler.rotates:
            for ue in served:
                backlog[ue] = backlog.pop(ue)

    def _segment(self, queue: _Queue, cap: int, done: int, retx: int, lost: bool) -> None:
        """Fill a transport block of `cap` bytes from the head of `queue` (which holds more, so the
        block is used up)."""
        queue.left -= cap
        while queue:
            sdu = queue[0]
            take = sdu.left if sdu.left < cap else cap
            sdu.left -= take
            cap -= take
            if done > sdu.done_tti:
                sdu.done_tti = done
            if retx > sdu.retx:
                sdu.retx = retx
            if lost:
                sdu.lost = True
            if sdu.left:
                break
            queue.popleft()
            self._on_sent(sdu)
            if not cap:
                break

    def _reserve(self, n: int, retx: int, rbs: int) -> None:
        """Reserve `rbs` RBs for each of the `retx` retransmissions of a transport block sent in TTI n."""
        res_tti, res_rb, ring = self._res_tti, self._res_rb, self._ring
        for j in range(1, retx + 1):
            tti = n + HARQ_RTT_TTIS * j
            slot = tti % ring
            if res_tti[slot] != tti:
                res_tti[slot] = tti
                res_rb[slot] = 0
            res_rb[slot] += rbs
