"""Outage intervals: merging and the arithmetic questions the radios ask."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from radios.config import ConfigError
from radios.outages import Outages, outage_intervals_ns


def test_intervals_are_half_open_and_merged():
    outages = Outages([(10, 20), (15, 30), (40, 50)])
    assert [outages.down_at(t) for t in (9, 10, 29, 30, 40, 50)] == [False, True, True, False, True, False]
    assert outages.first_down_in(0, 9) is None
    assert outages.first_down_in(0, 10) == 10
    assert outages.first_down_in(12, 100) == 12
    assert outages.first_down_in(30, 45) == 40
    assert outages.last_start_at_or_before(35) == 10 and outages.last_start_at_or_before(5) is None


def test_config_intervals_in_seconds_become_ns():
    assert outage_intervals_ns("f", [(0.5, 1.25)]) == [(500_000_000, 1_250_000_000)]
    with pytest.raises(ConfigError, match="f"):
        outage_intervals_ns("f", [(1.0, 1.0)])
    with pytest.raises(ConfigError, match="f"):
        outage_intervals_ns("f", [(1.0,)])


intervals = st.lists(st.tuples(st.integers(0, 100), st.integers(1, 30)).map(lambda p: (p[0], p[0] + p[1])),
                     max_size=6)


@given(intervals=intervals, t0=st.integers(0, 140), span=st.integers(0, 40))
def test_matches_brute_force(intervals, t0, span):
    outages = Outages(intervals)
    down = [t for t in range(0, 200) if any(s <= t < e for s, e in intervals)]
    assert [outages.down_at(t) for t in range(200)] == [t in down for t in range(200)]
    inside = [t for t in down if t0 <= t <= t0 + span]
    assert outages.first_down_in(t0, t0 + span) == (inside[0] if inside else None)


def test_truth_says_whether_any_interval_was_ever_set():
    outages = Outages()
    assert not outages and not outages.any
    outages.add(5, 6)
    assert outages and outages.any
