"""The receiver x sender knowledge table: newest wins, whatever the order of delivery."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from cosim.knowledge import FIELDS, NEVER, REWARD, Knowledge, Route


def _values(m: int, reward: float | list[float]) -> np.ndarray:
    v = np.zeros((len(FIELDS), m))
    v[REWARD] = reward
    return v


def test_newest_message_wins_over_older_and_duplicates():
    k = Knowledge(4)
    # receiver 0 gets sender 1's messages of t=30, then 10, then 30 again and 20 in one batch
    k.store([0], [1], [30], [35], [0], [Route.DIRECT_80211P], _values(1, 3.0))
    k.store([0, 0, 0], [1, 1, 1], [10, 30, 20], [40, 41, 42], [0, 1, 1],
            [Route.CELLULAR, Route.RELAYED, Route.CELLULAR], _values(3, [1.0, 9.0, 2.0]))
    assert k.timestamp_ns[0, 1] == 30 and k.arrival_ns[0, 1] == 35 and k.values[REWARD, 0, 1] == 3.0
    k.store([0, 0], [1, 1], [50, 40], [60, 61], [1, 1], [Route.RELAYED, Route.CELLULAR], _values(2, [5.0, 4.0]))
    assert k.timestamp_ns[0, 1] == 50 and k.values[REWARD, 0, 1] == 5.0 and k.path[0, 1] == Route.RELAYED


def test_one_message_arriving_twice_in_a_batch_keeps_the_last_copy_given():
    # the same message directly and through a relay, among other cells, interleaved
    k = Knowledge(4)
    k.store([2, 0, 2, 0, 1], [3, 1, 3, 1, 0], [70, 30, 70, 20, 5], [71, 31, 75, 21, 6], [0] * 5,
            [Route.DIRECT_80211P, Route.DIRECT_80211P, Route.RELAYED, Route.CELLULAR, Route.CELLULAR],
            _values(5, [1.0, 2.0, 3.0, 4.0, 5.0]))
    assert k.path[2, 3] == Route.RELAYED and k.arrival_ns[2, 3] == 75 and k.values[REWARD, 2, 3] == 3.0
    assert k.path[0, 1] == Route.DIRECT_80211P and k.timestamp_ns[0, 1] == 30 and k.values[REWARD, 0, 1] == 2.0
    assert k.timestamp_ns[1, 0] == 5 and k.path[1, 0] == Route.CELLULAR


def test_fresh_and_received_since_masks():
    k = Knowledge(3)
    k.store([0, 0], [1, 2], [100, 500], [110, 520], [0, 0], [0, 0], _values(2, 0.0))
    fresh = k.fresh(np.array([0]), now_ns=1000, freshness_ns=600)
    assert fresh.tolist() == [[False, False, True]]
    since = k.received_since(np.array([0]), np.array([200]))
    assert since.tolist() == [[False, False, True]]


def test_forget_and_grow():
    k = Knowledge(2)
    k.store([0, 1], [1, 0], [5, 6], [7, 8], [0, 0], [0, 0], _values(2, 1.0))
    k.ensure(5)
    assert k.capacity == 5 and k.timestamp_ns[0, 1] == 5 and k.timestamp_ns[4, 4] == NEVER
    k.forget(np.array([1]))
    assert k.timestamp_ns[0, 1] == NEVER and k.timestamp_ns[1, 0] == NEVER


@given(st.lists(st.tuples(st.integers(0, 2), st.integers(0, 2), st.integers(0, 4)), max_size=40),
       st.lists(st.integers(-1, 3), min_size=9, max_size=9))
@settings(max_examples=200, deadline=None)
def test_newest_is_per_cell_the_last_of_the_newest_copies_newer_than_the_table(pairs, held):
    k = Knowledge(3)
    k.timestamp_ns[:] = np.reshape(held, (3, 3))
    receivers, senders, timestamps = (np.array([p[i] for p in pairs], dtype=np.int64) for i in range(3))
    expected = {}
    for j, (r, s, t) in enumerate(pairs):  # a plain loop: later copies of the newest win
        if t > k.timestamp_ns[r, s] and ((r, s) not in expected or t >= pairs[expected[r, s]][2]):
            expected[r, s] = j
    assert k.newest(receivers, senders, timestamps).tolist() == sorted(expected.values())
    assert (k._newest_ns == NEVER).all() and (k._newest_at == -1).all()  # the scratch is left clean
