"""EDCA countdown arithmetic against a slot-by-slot simulation of 10.22.2.2."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from radios.ieee80211p.backoff import carry_over, countable_slots, due_ns
from radios.ieee80211p.cca import NEVER_NS

SLOT = 13_000
AIFS_BE = 32_000 + 6 * SLOT
AIFS_VALUES = [32_000 + aifsn * SLOT for aifsn in (2, 3, 6, 9)]


def slot_by_slot(gap_start: int, slots: int, busy: list[tuple[int, int]], aifs: int) -> int:
    """Step through boundaries: AIFS of idle medium, then one slot per decrement; a busy interval
    starting inside a slot freezes the counter; one starting exactly at a boundary does not stop a
    transmission there."""
    idle_since = gap_start
    for start, end in busy:
        if start <= idle_since < end:
            idle_since = end
    while True:
        upcoming = [s for s, _ in busy if s >= idle_since]
        next_busy = min(upcoming, default=None)
        t = idle_since + aifs
        if next_busy is not None and next_busy < t:
            idle_since = next(e for s, e in busy if s == next_busy)
            continue
        while slots > 0 and (next_busy is None or next_busy >= t + SLOT):
            slots -= 1
            t += SLOT
        if slots == 0:
            return t
        idle_since = next(e for s, e in busy if s == next_busy)


def analytic(gap_start: int, slots: int, busy: list[tuple[int, int]], aifs: int) -> int:
    """The medium's way: one busy period at a time, carried over once it is past."""
    for start, end in busy:
        if end <= gap_start:
            continue
        due = due_ns(gap_start, slots, start, end, aifs, SLOT)
        if due <= start:
            return due
        gap_start, slots = carry_over(gap_start, slots, start, end, aifs, SLOT)
    return due_ns(gap_start, slots, NEVER_NS, NEVER_NS, aifs, SLOT)


@st.composite
def busy_periods(draw) -> list[tuple[int, int]]:
    t, periods = draw(st.integers(0, 400_000)), []
    for _ in range(draw(st.integers(0, 6))):
        start = t + draw(st.integers(1, 400_000))
        t = start + draw(st.integers(1, 500_000))
        periods.append((start, t))
    return periods


@settings(max_examples=400, deadline=None)
@given(busy_periods(), st.integers(0, 300_000), st.integers(0, 40), st.sampled_from(AIFS_VALUES))
def test_countdown_matches_slot_by_slot(busy: list[tuple[int, int]], gap_start: int, slots: int,
                                        aifs: int) -> None:
    assert analytic(gap_start, slots, busy, aifs) == slot_by_slot(gap_start, slots, busy, aifs)


def test_idle_medium_counts_aifs_then_slots() -> None:
    assert due_ns(1_000, 3, NEVER_NS, NEVER_NS, AIFS_BE, SLOT) == 1_000 + AIFS_BE + 3 * SLOT


def test_busy_period_freezes_and_resumes_after_aifs() -> None:
    # 2 slots elapse before the busy period starting at AIFS + 2.5 slots; 3 remain after it.
    busy_start = AIFS_BE + 2 * SLOT + SLOT // 2
    assert countable_slots(0, busy_start, AIFS_BE, SLOT) == 2
    assert due_ns(0, 5, busy_start, 1_000_000, AIFS_BE, SLOT) == 1_000_000 + AIFS_BE + 3 * SLOT
    assert carry_over(0, 5, busy_start, 1_000_000, AIFS_BE, SLOT) == (1_000_000, 3)


def test_busy_start_exactly_on_the_last_boundary_does_not_stop_the_transmission() -> None:
    boundary = AIFS_BE + 4 * SLOT
    assert due_ns(0, 4, boundary, boundary + 100_000, AIFS_BE, SLOT) == boundary
    assert due_ns(0, 5, boundary, boundary + 100_000, AIFS_BE, SLOT) == boundary + 100_000 + AIFS_BE + SLOT


def test_counter_inside_a_busy_period_waits_for_its_end() -> None:
    assert due_ns(500_000, 2, 400_000, 900_000, AIFS_BE, SLOT) == 900_000 + AIFS_BE + 2 * SLOT
