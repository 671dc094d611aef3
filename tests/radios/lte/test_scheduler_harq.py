"""Scheduler orders and HARQ draws in isolation."""

from __future__ import annotations

import numpy as np
import pytest

from radios.lte.harq import HarqDraws, mean_retx_delivered
from radios.lte.scheduler import ProportionalFair, RoundRobin


class _Ue:
    def __init__(self, bits: int) -> None:
        self.bits = bits


def test_round_robin_is_the_backlog_ring():
    backlog = {"a": 1, "b": 1, "c": 1}
    assert list(RoundRobin().order(backlog, lambda ue: 0, 0)) == ["a", "b", "c"]


def test_proportional_fair_prefers_rate_then_the_starved():
    fast, slow = _Ue(800), _Ue(200)
    pf = ProportionalFair(window_ttis=10)
    backlog = {slow: 1, fast: 1}
    rate = lambda ue: ue.bits  # noqa: E731
    assert pf.order(backlog, rate, 0) == [fast, slow]  # equal (zero) averages: the higher rate first
    for n in range(5):
        pf.served(fast, 50 * 800, n)
    assert pf.order(backlog, rate, 5) == [slow, fast]  # fast's average is now far above slow's
    pf.forget(fast)
    assert pf.order(backlog, rate, 6)[0] is fast


def test_harq_draws_follow_the_truncated_geometric_law():
    draws = HarqDraws(np.random.default_rng(1), bler=0.5, max_retx=2)
    counts = np.bincount([draws.next() for _ in range(20000)], minlength=4) / 20000
    assert np.allclose(counts, [0.5, 0.25, 0.125, 0.125], atol=0.015)
    assert draws.lost == 3


def test_harq_extremes_and_the_conditional_mean():
    assert {HarqDraws(np.random.default_rng(0), 0.0, 3).next() for _ in range(100)} == {0}
    assert {HarqDraws(np.random.default_rng(0), 1.0, 3).next() for _ in range(100)} == {4}
    assert mean_retx_delivered(0.1, 3) == pytest.approx((0.09 + 2 * 0.009 + 3 * 0.0009) / (1 - 0.1**4))
    assert mean_retx_delivered(1.0, 3) == 0.0
