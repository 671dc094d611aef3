"""Uplink timing: SR occasion, grant, n+4 PUSCH, transmission, HARQ and backhaul, exact and on average."""

from __future__ import annotations

import numpy as np
import pytest
import simpy
from hypothesis import given, settings
from hypothesis import strategies as st

from radios.lte import expected_uplink_ms
from tests.radios.lte.conftest import EXACT, MS, at, build, place


def test_unloaded_push_reaches_the_server_at_the_modelled_instant(env, exact_net):
    # push at 2.5 ms; SR offset 7 of period 10: SR in subframe 7, grant in 10, PUSCH in 14,
    # decoded at the end of subframe 14 = 15 ms, backhaul 2 ms -> server at 17 ms.
    (ue,) = place(exact_net, [(0.0, 0.0)], offsets=[7])
    at(env, 2_500_000, lambda: exact_net.push(ue, b"m" * 300))
    env.run(until=100 * MS)
    row = exact_net.push_table()
    assert row["outcome"].tolist() == ["delivered"]
    assert (row["enb_ns"][0], row["server_ns"][0], row["end_ns"][0]) == (15 * MS, 17 * MS, 17 * MS)
    assert row["uplink_ns"][0] == 14_500_000


def test_push_exactly_at_an_sr_occasion_uses_it(env, exact_net):
    (ue,) = place(exact_net, [(0.0, 0.0)], offsets=[0])
    exact_net.push(ue, b"m")
    env.run(until=100 * MS)
    assert exact_net.push_table()["server_ns"][0] == (0 + 3 + 4 + 1 + 2) * MS


def test_preallocated_access_skips_sr_and_grant(env):
    net = build(env, access="preallocated", **EXACT)
    (ue,) = place(net, [(0.0, 0.0)], offsets=[7])
    at(env, 2_500_000, lambda: net.push(ue, b"m" * 300))
    env.run(until=100 * MS)
    assert net.push_table()["server_ns"][0] == (3 + 1 + 2) * MS


@given(offset=st.integers(0, 9), push_ns=st.integers(0, 50 * MS))
@settings(max_examples=60, deadline=None)
def test_sr_wait_is_the_time_to_the_next_occasion(offset, push_ns):
    env = simpy.Environment()
    net = build(env, **EXACT)
    (ue,) = place(net, [(0.0, 0.0)], offsets=[offset])
    at(env, push_ns, lambda: net.push(ue, b"m" * 100))
    env.run(until=200 * MS)
    sr_ms = next(n for n in range(-(-push_ns // MS), 10**6) if n % 10 == offset)
    assert net.push_table()["server_ns"][0] == (sr_ms + 3 + 4 + 1 + 2) * MS


def test_mean_over_random_offsets_matches_the_analytic_mean(env):
    # Defaults (BLER 0.1, 3 retx, 2 ms + U[0, 0.5 ms) backhaul), one push per UE at a random instant,
    # 20 ms apart so that the cell stays unloaded. Analytic: 5 + 3 + 4 + 1 + 8 E[k|ok] + 2.25 ms.
    p = 0.1
    e_k = sum(k * (1 - p) * p**k for k in range(4)) / (1 - p**4)
    analytic_ms = 5 + 3 + 4 + 1 + 8 * e_k + 2.0 + 0.25
    assert analytic_ms == pytest.approx(expected_uplink_ms(build(env).lte.config))
    net = build(env, seed=3)
    n = 2000
    ues = place(net, [(0.0, 0.0)] * n)
    rng = np.random.default_rng(11)
    for i, ue in enumerate(ues):
        at(env, i * 20 * MS + int(rng.integers(0, 20 * MS)), lambda ue=ue: net.push(ue, b"m" * 300))
    env.run(until=(n * 20 + 200) * MS)
    table = net.push_table()
    ok = table["outcome"] == "delivered"
    assert ok.sum() > 0.99 * n
    assert table["uplink_ns"][ok].mean() / MS == pytest.approx(analytic_ms, rel=0.02)


def test_each_retransmission_adds_exactly_one_harq_round_trip(env):
    net = build(env, seed=5, ul_bler=0.5, backhaul_jitter="none")
    ues = place(net, [(0.0, 0.0)] * 200, offsets=[0] * 200)
    for i, ue in enumerate(ues):
        at(env, i * 40 * MS, lambda ue=ue: net.push(ue, b"m" * 200))
    env.run(until=10_000 * MS)
    table = net.push_table()
    ok = table["outcome"] == "delivered"
    assert set(table["ul_retx"][ok].tolist()) == {0, 1, 2, 3}
    assert np.array_equal(table["uplink_ns"][ok], (10 + 8 * table["ul_retx"][ok]) * MS)


def test_retransmission_counts_follow_the_truncated_geometric_law(env):
    p, max_retx, n = 0.3, 3, 4000
    net = build(env, seed=9, ul_bler=p, max_retx=max_retx)
    ues = place(net, [(0.0, 0.0)] * 40)
    for step in range(n // 40):
        for ue in ues:
            at(env, step * 100 * MS + ue.node_id * MS, lambda ue=ue: net.push(ue, b"m" * 100))
    env.run(until=(n // 40 * 100 + 200) * MS)
    table = net.push_table()
    lost = table["outcome"] == "harq exhausted"
    assert set(table["outcome"][~lost].tolist()) == {"delivered"}
    observed = [np.sum((table["ul_retx"] == k) & ~lost) for k in range(max_retx + 1)] + [lost.sum()]
    expected = [n * (1 - p) * p**k for k in range(max_retx + 1)] + [n * p ** (max_retx + 1)]
    chi2 = sum((o - e) ** 2 / e for o, e in zip(observed, expected, strict=True))
    assert chi2 < 18.47  # chi-square, 4 degrees of freedom, 0.1 % significance


def test_bler_one_loses_every_message_as_harq_exhausted(env):
    net = build(env, ul_bler=1.0, backhaul_jitter="none")
    ues = place(net, [(0.0, 0.0)] * 8, offsets=[0] * 8)  # 8 x 6 RBs: one TTI
    for ue in ues:
        net.push(ue, b"m" * 100)
        net.pull(ue)
    env.run(until=1000 * MS)
    for table in (net.push_table(), net.pull_table()):
        assert set(table["outcome"].tolist()) == {"harq exhausted"}
        assert set(table["ul_retx"].tolist()) == {3}
    # first attempt in subframe 7, retransmissions in 15, 23, 31, given up at the end of 31
    assert set(net.push_table()["end_ns"].tolist()) == {32 * MS}
    assert len(net.delivery_table()["age_ns"]) == 0
