"""The channel core's event heap: a binary min-heap over (time, order) in a structured array (`state.EVENT`).

Plain Python over arrays, compiled with numba (`@njit(cache=True)`; `NUMBA_DISABLE_JIT=1` runs the same code
uncompiled). The heap grows by doubling when the caller has made room (`room`).
"""

from __future__ import annotations

from numba import njit

from radios.ieee80211p.state import EVENT_KINDS, PRIORITY_SHIFT


@njit(cache=True)
def _before(heap, i, j) -> bool:
    a, b = heap[i], heap[j]
    return a["time_ns"] < b["time_ns"] or (a["time_ns"] == b["time_ns"] and a["order"] < b["order"])


@njit(cache=True)
def _swap(heap, i, j) -> None:
    a, b = heap[i], heap[j]
    a["time_ns"], b["time_ns"] = b["time_ns"], a["time_ns"]
    a["order"], b["order"] = b["order"], a["order"]
    a["event"], b["event"] = b["event"], a["event"]


@njit(cache=True)
def push(heap, meta, time_ns: int, priority: int, sequence: int, kind: int, ref: int) -> None:
    """Add an event of a kind about `ref` (a row, a station, a counter); equal times are ordered by priority,
    then by sequence number."""
    i = meta[0]["heap_size"]
    meta[0]["heap_size"] = i + 1
    e = heap[i]
    e["time_ns"], e["order"], e["event"] = time_ns, (priority << PRIORITY_SHIFT) | sequence, ref * EVENT_KINDS + kind
    while i > 0:
        parent = (i - 1) // 2
        if not _before(heap, i, parent):
            break
        _swap(heap, i, parent)
        i = parent


@njit(cache=True)
def pop(heap, meta) -> None:
    """Remove the earliest event (read it at heap[0] first)."""
    n = meta[0]["heap_size"] - 1
    meta[0]["heap_size"] = n
    _swap(heap, 0, n)
    i = 0
    while True:
        left, right, smallest = 2 * i + 1, 2 * i + 2, i
        if left < n and _before(heap, left, smallest):
            smallest = left
        if right < n and _before(heap, right, smallest):
            smallest = right
        if smallest == i:
            return
        _swap(heap, i, smallest)
        i = smallest
