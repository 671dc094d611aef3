"""Capacity: RBs per TTI shared by the scheduler, segmentation, and latency growing with load."""

from __future__ import annotations

import numpy as np
import pytest
import simpy

from radios.lte.phy import UPLINK, bits_per_rb, rbs_needed
from tests.radios.lte.conftest import EXACT, MS, at, build, place


def test_golden_transport_block_sizes():
    # TS 36.211: 144 PUSCH / 120 PDSCH data REs per RB pair; TS 36.213 Table 7.2.3-1 efficiencies.
    assert bits_per_rb(UPLINK, 8) == 275  # floor(144 x 1.9141)
    assert bits_per_rb(1, 10) == 327  # floor(120 x 2.7305)
    assert rbs_needed(300 + 35, 275) == 10  # (335 x 8 + 24 CRC) / 275 = 9.83


@pytest.mark.parametrize("scheduler", ["round-robin", "proportional-fair"])
def test_ues_beyond_one_ttis_rbs_wait_whole_ttis(env, scheduler):
    # 12 UEs with the same SR offset, 10 RBs each: 5 fit in the 50 RBs of a TTI.
    net = build(env, scheduler=scheduler, **EXACT)
    ues = place(net, [(0.0, 0.0)] * 12, offsets=[0] * 12)
    for ue in ues:
        net.push(ue, b"m" * 300)
    env.run(until=100 * MS)
    server_ms = (net.push_table()["server_ns"] // MS).tolist()
    assert sorted(server_ms) == [10] * 5 + [11] * 5 + [12] * 2


def test_a_message_larger_than_a_ttis_rbs_is_segmented_over_ttis(env, exact_net):
    small, large = place(exact_net, [(0.0, 0.0)] * 2, offsets=[0, 0])
    exact_net.push(small, b"m" * 300)
    env.run(until=50 * MS)
    exact_net.push(large, b"m" * 3000)  # 3035 B: 50 RBs carry 1715 B, the rest needs a second TTI
    env.run(until=100 * MS)
    assert exact_net.push_table()["uplink_ns"].tolist() == [10 * MS, 11 * MS]


def test_round_robin_serves_the_least_recently_served_first(env, exact_net):
    # two UEs with ~5 TTIs of data each alternate TTIs (a served until drained would end ~5 TTIs early)
    a, b = place(exact_net, [(0.0, 0.0)] * 2, offsets=[0, 0])
    for _ in range(3):
        exact_net.push(a, b"a" * 2700)
        exact_net.push(b, b"b" * 2700)
    env.run(until=200 * MS)
    done = exact_net.push_table()["server_ns"].tolist()
    assert abs(max(done[0::2]) - max(done[1::2])) <= MS


def _mean_uplink_ms(n_ues: int, message_bytes: int) -> float:
    env = simpy.Environment()
    net = build(env, seed=2)
    ues = place(net, [(0.0, 0.0)] * n_ues)
    rng = np.random.default_rng(4)
    for ue, phase in zip(ues, rng.integers(0, 100 * MS, n_ues).tolist(), strict=True):
        for k in range(20):
            at(env, phase + k * 100 * MS, lambda ue=ue: net.push(ue, b"m" * message_bytes))
    env.run(until=2500 * MS)
    table = net.push_table()
    return float(table["uplink_ns"][table["outcome"] == "delivered"].mean() / MS)


def test_latency_grows_with_load():
    light, heavy = _mean_uplink_ms(10, 1500), _mean_uplink_ms(105, 1500)  # ~95 % of the uplink RBs
    assert heavy > light + 2.0


def test_backlogged_cell_keeps_every_rb_busy(env, exact_net):
    # far more data than capacity: from the first PUSCH TTI on, each TTI carries 50 RBs until drained
    ues = place(exact_net, [(0.0, 0.0)] * 50, offsets=[0] * 50)
    for ue in ues:
        exact_net.push(ue, b"m" * 300)  # 10 RBs each: 5 UEs per TTI, 10 TTIs
    env.run(until=200 * MS)
    server_ms = exact_net.push_table()["server_ns"] // MS
    assert np.bincount(server_ms).tolist()[10:] == [5] * 10
