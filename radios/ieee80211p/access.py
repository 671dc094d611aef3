"""EDCA channel access for broadcast (IEEE 802.11-2016, 10.22.2) in the channel core, per node and access category.

A frame arriving at an idle counter and a medium idle for at least AIFS[AC] goes on air at once; otherwise a
backoff is drawn uniformly in [0, CW] and counted down: once the medium has been idle for AIFS[AC], the counter
drops by one at every further slot boundary of idle medium, and the frame goes on air at the boundary where it
reaches 0 (10.22.2.2). A busy medium freezes it (slots fully elapsed before count) until the next idle period.
Broadcast frames are never acknowledged nor retried, so CW returns to CWmin after every transmission, and a
post-transmission backoff is drawn. When counters of several ACs of one node reach 0 at the same boundary, the
highest AC transmits and the others behave as after a collision (10.22.2.4): CW doubles (up to CWmax) and a new
backoff is drawn. Only a node's own counters are touched when its medium turns busy or idle, so the cost per
frame follows the nodes that sense it. Plain Python over arrays (`state`), compiled with numba.
"""

from __future__ import annotations

from numba import njit

from radios.ieee80211p.constants import SLOT_NS
from radios.ieee80211p.heap import push
from radios.ieee80211p.state import DUE, FOREVER_NS, PRIORITY


@njit(cache=True)
def draw_backoff(c, backoffs, backoff_cw, meta) -> int:
    """A backoff uniform in [0, CW] slots (10.22.2.2), from the next pre-drawn uniform (or a fixed count)."""
    i = meta[0]["backoff_used"]
    meta[0]["backoff_used"] = i + 1
    backoff_cw[i] = c["cw"]
    if meta[0]["fixed_backoffs"]:
        return int(backoffs[i])
    return int(backoffs[i] * (c["cw"] + 1))


@njit(cache=True)
def _schedule(c, heap, meta, station: int, ac: int) -> None:
    """The counter reaches 0 at due_ns: if it has a frame, that is when it may go on air."""
    if c["queued"] > 0:  # (an event left behind by a counter retimed since is ignored: it is not due then)
        push(heap, meta, c["due_ns"], PRIORITY[DUE], 4 * station + ac, DUE, 4 * station + ac)


@njit(cache=True)
def freeze(counters, station: int, now_ns: int) -> None:
    """The node's medium turned busy now: count the slots elapsed in the idle period in, and stop."""
    for ac in range(counters.shape[1]):
        c = counters[station, ac]
        if not c["counting"] or c["due_ns"] == FOREVER_NS:
            continue
        if c["queued"] == 0 and c["due_ns"] <= now_ns:  # the post-transmission backoff was over
            c["counting"], c["slots_left"], c["due_ns"] = False, 0, FOREVER_NS
            continue
        c["slots_left"] -= max((now_ns - c["gap_start_ns"] - c["aifs_ns"]) // SLOT_NS, 0)
        c["due_ns"] = FOREVER_NS


@njit(cache=True)
def resume(counters, heap, meta, station: int, now_ns: int) -> None:
    """The node's medium turned idle now: each counting counter resumes after AIFS."""
    for ac in range(counters.shape[1]):
        c = counters[station, ac]
        if c["counting"]:
            c["gap_start_ns"] = now_ns
            c["due_ns"] = now_ns + c["aifs_ns"] + c["slots_left"] * SLOT_NS
            _schedule(c, heap, meta, station, ac)


@njit(cache=True)
def enqueue(st, counters, queues, heap, meta, backoffs, backoff_cw, station: int, ac: int, frame_id: int,
            airtime_ns: int, now_ns: int) -> None:
    """Queue a frame (the caller has checked the queue's bound); an idle counter starts counting: at once
    on a medium idle for AIFS, else after a backoff."""
    c = counters[station, ac]
    slot = queues[station, ac, (c["head"] + c["queued"]) % queues.shape[2]]
    slot["frame_id"], slot["airtime_ns"] = frame_id, airtime_ns
    c["queued"] += 1
    meta[0]["queued"] += 1
    post_backoff_over = c["queued"] == 1 and c["due_ns"] <= now_ns
    if c["counting"] and not post_backoff_over:
        if c["queued"] == 1 and c["due_ns"] != FOREVER_NS:  # a post-transmission backoff still running
            _schedule(c, heap, meta, station, ac)
        return
    c["counting"] = True
    s = st[station]
    if not s["busy"] and now_ns - s["idle_since_ns"] >= c["aifs_ns"]:
        c["slots_left"], c["gap_start_ns"], c["due_ns"] = 0, s["idle_since_ns"], now_ns
    else:
        c["slots_left"] = draw_backoff(c, backoffs, backoff_cw, meta)
        c["gap_start_ns"] = now_ns if s["busy"] else s["idle_since_ns"]
        after_backoff_ns = c["gap_start_ns"] + c["aifs_ns"] + c["slots_left"] * SLOT_NS
        c["due_ns"] = FOREVER_NS if s["busy"] else max(after_backoff_ns, now_ns)
    if c["due_ns"] != FOREVER_NS:
        _schedule(c, heap, meta, station, ac)


@njit(cache=True)
def _restart(c, backoffs, backoff_cw, meta, now_ns: int) -> None:
    """After a transmission attempt: a new backoff, counted once the node's medium is idle again."""
    c["counting"] = True
    c["slots_left"] = draw_backoff(c, backoffs, backoff_cw, meta)
    c["gap_start_ns"], c["due_ns"] = now_ns, FOREVER_NS


@njit(cache=True)
def begin_transmission(counters, backoffs, backoff_cw, meta, station: int, now_ns: int) -> int:
    """Resolve the node's internal contention among the counters reaching 0 now; returns the winning access
    category, whose frame is at the head of its queue (the caller takes it with `take_head`)."""
    winner = -1
    for ac in range(counters.shape[1]):
        c = counters[station, ac]
        if c["counting"] and c["queued"] > 0 and c["due_ns"] == now_ns:
            winner = ac
    for ac in range(winner):  # internal collision: as after an unsuccessful attempt
        c = counters[station, ac]
        if c["counting"] and c["queued"] > 0 and c["due_ns"] == now_ns:
            c["cw"] = min(2 * c["cw"] + 1, c["cw_max"])
            _restart(c, backoffs, backoff_cw, meta, now_ns)
    c = counters[station, winner]
    c["cw"] = c["cw_min"]  # broadcast: no acknowledgement, no retry
    _restart(c, backoffs, backoff_cw, meta, now_ns)
    return winner


@njit(cache=True)
def take_head(counters, queues, meta, station: int, ac: int) -> tuple[int, int]:
    """Take the frame at the head of a queue: (frame id, airtime)."""
    meta[0]["queued"] -= 1
    c = counters[station, ac]
    slot = queues[station, ac, c["head"]]
    c["head"] = (c["head"] + 1) % queues.shape[2]
    c["queued"] -= 1
    return slot["frame_id"], slot["airtime_ns"]
