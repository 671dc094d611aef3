"""EDCA backoff countdown, computed analytically from a node's busy summary (no per-slot events).

IEEE 802.11-2016, 10.22.2.2 (EDCA backoff procedure) as Veins and ns-3 model it: once the medium has
been idle for AIFS[AC], the backoff counter drops by one at every further slot boundary of idle medium;
the frame goes on air at the boundary where the counter reaches 0. A busy period freezes the counter
(slots fully elapsed before it count), and the countdown resumes after the next AIFS of idle medium.
A signal arriving exactly at a boundary does not stop a transmission there: carrier sense cannot
detect it in that instant (CCA takes aCCATime, 17.3.10.6).

A counter is described by the start of the idle period it counts in (`gap_start`) and the slots left at
that start; the node's latest busy period [busy_start, busy_end) is the only busy time known after it.
"""

from __future__ import annotations


def countable_slots(gap_start: int, busy_start: int, aifs_ns: int, slot_ns: int) -> int:
    """Slot boundaries after AIFS in the idle time [gap_start, busy_start) (negative: not even AIFS)."""
    return (busy_start - gap_start - aifs_ns) // slot_ns


def due_ns(gap_start: int, slots_left: int, busy_start: int, busy_end: int, aifs_ns: int,
           slot_ns: int) -> int:
    """When the counter reaches 0: in its idle period if the busy period ahead lets it, else after it."""
    if gap_start < busy_start:
        countable = countable_slots(gap_start, busy_start, aifs_ns, slot_ns)
        if slots_left <= countable:
            return gap_start + aifs_ns + slots_left * slot_ns
        return busy_end + aifs_ns + (slots_left - max(countable, 0)) * slot_ns
    return max(gap_start, busy_end) + aifs_ns + slots_left * slot_ns


def carry_over(gap_start: int, slots_left: int, busy_start: int, busy_end: int, aifs_ns: int,
               slot_ns: int) -> tuple[int, int]:
    """A counter that did not reach 0 before the node's latest busy period ended, restated from that
    period's end (gap start, slots left) so the period can be forgotten."""
    if gap_start < busy_start:
        slots_left -= max(countable_slots(gap_start, busy_start, aifs_ns, slot_ns), 0)
    return max(gap_start, busy_end), slots_left
