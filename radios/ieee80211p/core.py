"""The channel core: a sequential simulation of every node's PHY and MAC over its own event heap, run up to a
given time in one call (Veins' PhyLayer80211p, Decider80211p and Mac1609_4 in one loop over scalar state).

Events: a signal arrives at a node, a signal ends there, a node's own transmission ends, an EDCA counter
reaches 0. At its arrival a node that is neither transmitting nor locked locks on a frame whose power is at or
above the sensitivity; later overlapping frames are interference only (no capture). While locked, the node
keeps the maximum, over the frame after its preamble, of the summed power of the other signals (the
interference is piecewise constant and rises only when a signal arrives, so it is taken at the preamble's end
and at every later arrival): the minimum SINR, which the medium's decoding step turns into the NIST draw.
Carrier sense (17.3.10.6): a node is busy while it transmits, while it is locked, or while the total received
energy is at or above the CCA threshold; it tells the node's EDCA counters (`access`) when that changes.
The faded powers come with each transmission (pre-drawn factors by distance group); what feeds nothing back
(SINR, decode, records, deliveries) is left to the caller. Plain Python over arrays (`state`), compiled with
numba (`@njit(cache=True)`; `NUMBA_DISABLE_JIT=1` runs the same code uncompiled).
"""

from __future__ import annotations

from numba import njit

from radios.ieee80211p.access import begin_transmission, enqueue, freeze, resume, take_head
from radios.ieee80211p.constants import PREAMBLE_NS
from radios.ieee80211p.frames import Reason
from radios.ieee80211p.heap import pop, push
from radios.ieee80211p.state import (
    ARRIVE,
    DUE,
    END,
    EVENT_KINDS,
    FOREVER_NS,
    LOCKED,
    PENDING,
    PRIORITY,
    PRIORITY_SHIFT,
    TX_END,
)

DONE, NEED_ROOM = 0, 1
_BELOW, _TX, _BUSY, _REMOVED = (int(r) for r in (Reason.BELOW_SENSITIVITY, Reason.TRANSMITTING, Reason.RECEIVER_BUSY,
                                                 Reason.NODE_REMOVED))


@njit(cache=True)
def _sense(st, counters, heap, meta, station: int, now_ns: int) -> None:
    """Re-evaluate carrier sense at a node after an event there; tell its counters of a change."""
    s = st[station]
    busy = s["tx_end_ns"] > now_ns or s["lock_row"] >= 0 or s["energy_mw"] >= meta[0]["cca_threshold_mw"]
    if busy == s["busy"]:
        return
    s["busy"] = busy
    if busy:
        s["busy_since_ns"] = now_ns
        freeze(counters, station, now_ns)
    else:
        s["past_busy_ns"] += now_ns - s["busy_since_ns"]
        s["idle_since_ns"] = now_ns
        resume(counters, heap, meta, station, now_ns)


@njit(cache=True)
def _interference_mw(s) -> float:
    """The summed power of the signals at a locked node other than the one it is locked on."""
    return s["energy_mw"] - s["lock_power_mw"] if s["signals"] > 1 else 0.0


@njit(cache=True)
def _before_event(s, now_ns: int) -> None:
    """A locked node's interference at its preamble's end, taken at the first event after it (the state
    then is what it was at the preamble's end)."""
    if s["lock_row"] >= 0 and s["interference_due"] and now_ns > s["preamble_end_ns"]:
        s["max_interference_mw"] = _interference_mw(s)
        s["interference_due"] = False


@njit(cache=True)
def _arrive(st, counters, heap, meta, rx, row: int, now_ns: int) -> None:
    """A signal arrives at a node: it locks on it, or the signal is lost there (and why); either way it adds
    to the node's energy and interference."""
    r = rx[row % rx.size]
    if r["status"] != PENDING:  # the node left
        return
    station = r["station"]
    s = st[station]
    _before_event(s, now_ns)
    s["energy_mw"] += r["power_mw"]
    s["signals"] += 1
    if r["power_mw"] < meta[0]["sensitivity_mw"]:
        r["status"] = _BELOW
    elif s["tx_end_ns"] > now_ns:
        r["status"] = _TX
    elif s["lock_row"] >= 0:
        r["status"] = _BUSY
    else:
        r["status"] = LOCKED
        s["lock_row"], s["lock_power_mw"], s["preamble_end_ns"] = row, r["power_mw"], now_ns + PREAMBLE_NS
        s["max_interference_mw"], s["interference_due"] = 0.0, True
    if s["lock_row"] >= 0 and s["lock_row"] != row and not s["interference_due"]:
        s["max_interference_mw"] = max(s["max_interference_mw"], _interference_mw(s))
    _sense(st, counters, heap, meta, station, now_ns)


@njit(cache=True)
def _end(st, counters, heap, meta, rx, row: int, now_ns: int) -> None:
    """A signal ends at a node; a lock on it ends with the interference it saw."""
    r = rx[row % rx.size]
    if r["status"] == _REMOVED:
        return
    station = r["station"]
    s = st[station]
    _before_event(s, now_ns)
    s["signals"] -= 1
    s["energy_mw"] = s["energy_mw"] - r["power_mw"] if s["signals"] > 0 else 0.0
    if s["lock_row"] == row:
        r["interference_mw"] = s["max_interference_mw"]
        s["lock_row"] = -1
    _sense(st, counters, heap, meta, station, now_ns)


@njit(cache=True)
def _transmit(st, counters, heap, meta, txs, rx, near, near_count, row_of, fading, fading_used, station: int,
              frame_id: int, airtime_ns: int, now_ns: int) -> None:
    """A frame goes on air from a node: its signal at every node within range, with fresh fading factors."""
    tx_id = meta[0]["next_tx"]
    meta[0]["next_tx"] = tx_id + 1
    tx = txs[tx_id % txs.size]
    tx["frame_id"], tx["sender"], tx["start_ns"], tx["airtime_ns"] = frame_id, station, now_ns, airtime_ns
    tx["consumed"] = False
    st[station]["tx_end_ns"] = now_ns + airtime_ns
    _sense(st, counters, heap, meta, station, now_ns)
    push(heap, meta, now_ns + airtime_ns, PRIORITY[TX_END], station, TX_END, station)
    grid_row = row_of[station]
    tx["first_row"], tx["receivers"] = meta[0]["next_row"], near_count[grid_row]
    for j in range(near_count[grid_row]):  # in order of propagation delay
        nb = near[grid_row, j]
        row = meta[0]["next_row"]
        meta[0]["next_row"] = row + 1
        r = rx[row % rx.size]
        r["tx_id"], r["station"] = tx_id, nb["station"]
        r["distance_m"], r["delay_ns"] = nb["distance_m"], nb["delay_ns"]
        r["status"], r["interference_mw"] = PENDING, 0.0
        power_mw = nb["median_mw"]
        group = nb["group"]
        if group >= 0:
            power_mw *= fading[group, fading_used[group]]
            fading_used[group] += 1
        r["power_mw"] = min(power_mw, meta[0]["tx_mw"])
    tx["finish_ns"] = now_ns + airtime_ns
    meta[0]["latest_finish_ns"] = max(meta[0]["latest_finish_ns"], tx["finish_ns"])
    if tx["receivers"] > 0:
        tx["finish_ns"] += rx[(tx["first_row"] + tx["receivers"] - 1) % rx.size]["delay_ns"]
        meta[0]["latest_finish_ns"] = max(meta[0]["latest_finish_ns"], tx["finish_ns"])
        for kind in (ARRIVE, END):
            push(heap, meta, now_ns + rx[tx["first_row"] % rx.size]["delay_ns"] + (airtime_ns if kind == END else 0),
                 PRIORITY[kind], tx["first_row"], kind, tx["first_row"])


@njit(cache=True)
def _signals(st, counters, heap, meta, txs, rx, kind: int, first: int, until_ns: int) -> None:
    """A frame's arrivals (or ends) at its receivers, listed by delay from `row` on: each is handled in turn
    while it comes before every event in the heap (a merge of the frames' streams); the next one to wait
    takes the frame's one place in the heap."""
    tx = txs[rx[first % rx.size]["tx_id"] % txs.size]
    offset_ns = tx["start_ns"] + (tx["airtime_ns"] if kind == END else 0)
    order = PRIORITY[kind] << PRIORITY_SHIFT
    for row in range(first, tx["first_row"] + tx["receivers"]):
        time_ns = offset_ns + rx[row % rx.size]["delay_ns"]
        top = heap[0]
        if time_ns > until_ns or (meta[0]["heap_size"] > 0 and (
                top["time_ns"] < time_ns or (top["time_ns"] == time_ns and top["order"] < order | row))):
            push(heap, meta, time_ns, PRIORITY[kind], row, kind, row)
            return
        meta[0]["now_ns"] = time_ns
        if kind == ARRIVE:
            _arrive(st, counters, heap, meta, rx, row, time_ns)
        else:
            _end(st, counters, heap, meta, rx, row, time_ns)


@njit(cache=True)
def _room(heap, meta, txs, rx, near, fading_used) -> bool:
    """Whether a transmission fits: to every node, with its heap events and draws."""
    m = meta[0]
    n = near.shape[1]
    fits = (m["heap_size"] + 4 * near.shape[0] + 8 <= heap.size and m["next_tx"] - m["oldest_tx"] < txs.size
            and m["next_row"] + n - m["oldest_row"] <= rx.size and m["backoff_used"] + 8 <= m["backoff_size"])
    return fits and fading_used.max() + n <= m["fading_size"]


@njit(cache=True)
def advance(st, counters, queues, heap, meta, txs, rx, near, near_count, row_of, fading, fading_used, backoffs,
            backoff_cw, until_ns: int) -> int:
    """Run every event up to and including until_ns; NEED_ROOM if the rings, heap or draws must grow first."""
    while meta[0]["heap_size"] > 0 and heap[0]["time_ns"] <= until_ns:
        if meta[0]["heap_size"] + 8 > heap.size or (heap[0]["event"] % EVENT_KINDS == DUE
                                                      and not _room(heap, meta, txs, rx, near, fading_used)):
            return NEED_ROOM
        e = heap[0]
        now_ns, kind, ref = e["time_ns"], e["event"] % EVENT_KINDS, e["event"] // EVENT_KINDS
        pop(heap, meta)
        meta[0]["now_ns"] = now_ns
        if kind in (ARRIVE, END):
            _signals(st, counters, heap, meta, txs, rx, kind, ref, until_ns)
        elif kind == TX_END:
            _sense(st, counters, heap, meta, ref, now_ns)
        else:
            station, ac = ref // 4, ref % 4
            c = counters[station, ac]
            if c["counting"] and c["queued"] > 0 and c["due_ns"] == now_ns:
                winner = begin_transmission(counters, backoffs, backoff_cw, meta, station, now_ns)
                frame_id, airtime_ns = take_head(counters, queues, meta, station, winner)
                _transmit(st, counters, heap, meta, txs, rx, near, near_count, row_of, fading, fading_used, station,
                          frame_id, airtime_ns, now_ns)
    meta[0]["now_ns"] = max(meta[0]["now_ns"], until_ns)
    return DONE


@njit(cache=True)
def run(st, counters, queues, heap, meta, txs, rx, near, near_count, row_of, fading, fading_used, backoffs,
        backoff_cw, until_ns: int, station: int, ac: int, frame_id: int, airtime_ns: int,
        earliest: bool) -> tuple[int, bool, int]:
    """Advance to until_ns; then, if `station` >= 0, queue a frame there at until_ns and advance again (an idle
    medium sends it at once). Returns (DONE or NEED_ROOM, whether the frame was queued, `next_wake_ns`)."""
    if advance(st, counters, queues, heap, meta, txs, rx, near, near_count, row_of, fading, fading_used, backoffs,
               backoff_cw, until_ns) == NEED_ROOM:
        return NEED_ROOM, False, -1
    if station >= 0:
        if meta[0]["heap_size"] + 8 > heap.size or meta[0]["backoff_used"] + 8 > meta[0]["backoff_size"]:
            return NEED_ROOM, False, -1
        enqueue(st, counters, queues, heap, meta, backoffs, backoff_cw, station, ac, frame_id, airtime_ns, until_ns)
        if advance(st, counters, queues, heap, meta, txs, rx, near, near_count, row_of, fading, fading_used,
                   backoffs, backoff_cw, until_ns) == NEED_ROOM:
            return NEED_ROOM, True, -1
    return DONE, station >= 0, next_wake_ns(heap, meta, txs, earliest)


@njit(cache=True)
def next_wake_ns(heap, meta, txs, earliest: bool) -> int:
    """When the medium must look again: the earliest counter due or frame end (for exact callbacks), or the
    latest event known (only to keep the simulation running until the work is done); -1 if none."""
    m = meta[0]
    wake = -1 if earliest or m["latest_finish_ns"] <= m["now_ns"] else m["latest_finish_ns"]
    for i in range(m["heap_size"]):
        time_ns = heap[i]["time_ns"]
        if (heap[i]["event"] % EVENT_KINDS == DUE or not earliest) and (wake < 0 or (time_ns < wake) == earliest):
            wake = time_ns
    if not earliest:
        return wake
    for tx_id in range(m["oldest_tx"], m["next_tx"]):
        finish_ns = txs[tx_id % txs.size]["finish_ns"]
        if finish_ns > m["now_ns"] and (wake < 0 or (finish_ns < wake) == earliest):
            wake = finish_ns
    return wake


@njit(cache=True)
def leave(st, counters, txs, rx, meta, station: int, now_ns: int) -> None:
    """A node leaves: its receptions not decided yet (locked, or still to arrive, on frames that have not ended
    at their farthest receiver) end with NODE_REMOVED, and its counters stop."""
    m = meta[0]
    for tx_id in range(m["oldest_tx"], m["next_tx"]):
        tx = txs[tx_id % txs.size]
        if tx["finish_ns"] <= now_ns:
            continue
        for row in range(tx["first_row"], tx["first_row"] + tx["receivers"]):
            r = rx[row % rx.size]
            if r["station"] == station and (r["status"] == LOCKED or r["status"] == PENDING):
                r["status"] = _REMOVED
    m["queued"] -= counters[station]["queued"].sum()
    join(st, counters, station)
    st[station]["alive"] = False


@njit(cache=True)
def join(st, counters, station: int) -> None:
    """A node joins (or leaves): no lock, no signal, idle, nothing accounted, counters idle with CWmin."""
    s = st[station]
    s["alive"], s["tx_end_ns"], s["lock_row"], s["energy_mw"], s["signals"] = True, -FOREVER_NS, -1, 0.0, 0
    s["busy"], s["busy_since_ns"], s["idle_since_ns"], s["past_busy_ns"] = False, 0, -FOREVER_NS, 0
    for ac in range(counters.shape[1]):
        c = counters[station, ac]
        c["cw"], c["counting"], c["slots_left"], c["due_ns"] = c["cw_min"], False, 0, FOREVER_NS
        c["head"], c["queued"] = 0, 0
