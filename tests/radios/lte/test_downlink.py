"""Pull path: request uplink, server, backhaul, downlink TTI + decode, response size and delivery."""

from __future__ import annotations

import numpy as np
import pytest

from radios.lte import expected_downlink_ms
from tests.radios.lte.conftest import EXACT, MS, at, build, place


def test_unloaded_pull_is_delivered_at_the_modelled_instants(env, exact_net):
    sender, receiver = place(exact_net, [(10.0, 0.0), (20.0, 0.0)], offsets=[0, 3])
    got = []
    exact_net.on_delivery[receiver] = got.append
    exact_net.push(sender, b"hello")  # SR 0, PUSCH 7, eNB 8 ms, server 10 ms
    # pull at 50.5 ms: SR 53, PUSCH 60, eNB 61, server 63, eNB 65, sent in TTI 65, decoded 66 + 4 = 70 ms
    at(env, 50_500_000, lambda: exact_net.pull(receiver))
    env.run(until=200 * MS)
    (delivery,) = got
    assert (delivery.pull_ns, delivery.served_ns, delivery.delivered_ns) == (50_500_000, 63 * MS, 70 * MS)
    (message,) = delivery.messages
    assert (message.sender, message.push_ns, message.server_ns, message.payload) == (0, 0, 10 * MS, b"hello")
    pulls = exact_net.pull_table()
    assert pulls["outcome"].tolist() == ["delivered"]
    times = (pulls["enb_ns"][0], pulls["dl_enb_ns"][0], pulls["round_trip_ns"][0])
    assert times == (61 * MS, 65 * MS, 19_500_000)
    assert (pulls["n_messages"][0], pulls["response_bytes"][0]) == (1, 8 + 5 + 8)
    rows = exact_net.delivery_table()
    assert rows["age_ns"].tolist() == [70 * MS]
    assert rows["downlink_ns"].tolist() == [7 * MS]
    assert rows["server_wait_ns"].tolist() == [53 * MS]


def test_the_requester_gets_neither_its_own_message_nor_far_ones(env, exact_net):
    me, near, far = place(exact_net, [(10.0, 10.0), (300.0, 10.0), (900.0, 10.0)], offsets=[0, 0, 0])
    got = []
    exact_net.on_delivery[me] = got.append
    for ue in (me, near, far):
        exact_net.push(ue, bytes([ue.node_id]))
    at(env, 40 * MS, lambda: exact_net.pull(me))
    env.run(until=200 * MS)
    assert [m.sender for m in got[0].messages] == [near.node_id]


def test_response_size_drives_downlink_ttis(env, exact_net):
    # 60 neighbours x (300 + 8) B + 8 + 35 = 18523 B: 327 bits/RB -> 454 RBs = 10 TTIs of 50 RBs
    ues = place(exact_net, [(float(i), 0.0) for i in range(61)], offsets=[0] * 61)
    got = []
    exact_net.on_delivery[ues[0]] = got.append
    for ue in ues[1:]:
        exact_net.push(ue, b"m" * 300)
    at(env, 100 * MS, lambda: exact_net.pull(ues[0]))
    env.run(until=400 * MS)
    pulls = exact_net.pull_table()
    assert pulls["response_bytes"][0] == 8 + 60 * 308
    first_tti_ms = -(-pulls["dl_enb_ns"][0] // MS)
    assert got[0].delivered_ns == (first_tti_ms + 10 + 4) * MS
    assert len(got[0].messages) == 60


def test_network_hook_gets_every_delivery_of_an_instant_in_one_batch(env, exact_net):
    ues = place(exact_net, [(0.0, 0.0)] * 4, offsets=[0] * 4)
    batches = []
    exact_net.on_deliveries = batches.append
    for ue in ues:
        exact_net.push(ue, b"x")
    at(env, 40 * MS, lambda: [exact_net.pull(ue) for ue in ues])
    env.run(until=200 * MS)
    assert len(batches) == 1
    assert sorted(d.receiver for d in batches[0]) == [0, 1, 2, 3]
    assert all(len(d.messages) == 3 for d in batches[0])


def test_mean_downlink_latency_matches_the_analytic_mean(env):
    # one-message responses, pulls 20 ms apart at random instants: backhaul 2.25 + TTI wait 0.5 + 1
    # + decode 4 + 8 E[k|ok] ms
    net = build(env, seed=21)
    n = 1500
    ues = place(net, [(0.0, 0.0)] * (n + 1))
    for k in range(n * 20 // 500 + 1):
        at(env, k * 500 * MS, lambda: net.push(ues[0], b"m" * 100))
    rng = np.random.default_rng(5)
    for i, ue in enumerate(ues[1:]):
        at(env, 100 * MS + i * 20 * MS + int(rng.integers(0, 20 * MS)), lambda ue=ue: net.pull(ue))
    env.run(until=(n * 20 + 300) * MS)
    rows = net.delivery_table()
    assert rows["downlink_ns"].size > 0.98 * n
    assert rows["downlink_ns"].mean() / MS == pytest.approx(expected_downlink_ms(net.lte.config), rel=0.02)
    p = 0.1
    e_k = sum(k * (1 - p) * p**k for k in range(4)) / (1 - p**4)
    assert expected_downlink_ms(net.lte.config) == pytest.approx(2.25 + 0.5 + 1 + 4 + 8 * e_k)


def test_bler_one_on_the_downlink_loses_every_response(env):
    net = build(env, dl_bler=1.0, **{k: v for k, v in EXACT.items() if k != "dl_bler"})
    a, b = place(net, [(0.0, 0.0)] * 2, offsets=[0, 0])
    net.push(a, b"x")
    at(env, 40 * MS, lambda: net.pull(b))
    env.run(until=300 * MS)
    pulls = net.pull_table()
    assert pulls["outcome"].tolist() == ["harq exhausted"]
    assert pulls["dl_retx"].tolist() == [3]
    assert len(net.delivery_table()["age_ns"]) == 0
