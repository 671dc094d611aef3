"""Coverage, outages, UEs joining and leaving, accounting of every message, determinism."""

from __future__ import annotations

import numpy as np
import pytest
import simpy
from hypothesis import given, settings
from hypothesis import strategies as st

from radios.lte.cells import NO_CELL, hex_sites
from radios.relay import RelayConfig
from tests.radios.lte.conftest import EXACT, MS, at, build, place


def test_a_vehicle_outside_every_cell_cannot_push_or_pull(env, exact_net):
    (ue,) = place(exact_net, [(1500.0, 0.0)])
    assert ue.cell == NO_CELL
    env.run(until=1)
    exact_net.push(ue, b"m")
    exact_net.pull(ue)
    env.run(until=100 * MS)
    for table in (exact_net.push_table(), exact_net.pull_table()):
        assert table["outcome"].tolist() == ["no coverage"]
        assert table["end_ns"].tolist() == [1]


def test_attachment_follows_positions_to_the_nearest_site_in_range(env):
    net = build(env, sites_xy_m=((0.0, 0.0), (1500.0, 0.0)), **EXACT)
    (ue,) = place(net, [(100.0, 0.0)])
    assert ue.cell == 0
    net.lte.set_positions(np.array([0]), np.array([[1000.0, 0.0]]))
    assert ue.cell == 1
    net.lte.set_positions(np.array([0, 99]), np.array([[750.0, 3000.0], [0.0, 0.0]]))  # 99 is not a UE
    assert ue.cell == NO_CELL
    net.lte.set_positions(np.array([], dtype=int), np.empty((0, 2)))  # no vehicle on the road: a no-op
    with pytest.raises(ValueError, match="1 node ids but 2 positions"):
        net.lte.set_positions(np.array([0]), np.zeros((2, 2)))


def test_hexagonal_sites_are_one_isd_apart():
    sites = np.array(hex_sites((100.0, -50.0), 500.0, 1))
    assert len(sites) == 7 and len(hex_sites((0.0, 0.0), 500.0, 2)) == 19
    assert tuple(sites[0]) == (100.0, -50.0)
    assert np.allclose(np.hypot(*(sites[1:] - sites[0]).T), 500.0)


def test_distance_band_cqi_changes_the_rbs_a_message_needs(env):
    net = build(env, ul_cqi_by_distance=((200.0, 15), (1000.0, 1)), **EXACT)
    near, far = place(net, [(100.0, 0.0), (900.0, 0.0)], offsets=[0, 0])
    net.push(near, b"m" * 300)
    net.push(far, b"m" * 300)  # 21 bits/RB at CQI 1: 129 RBs, 3 TTIs
    env.run(until=100 * MS)
    assert (near.bits_per_rb[0], far.bits_per_rb[0]) == (799, 21)
    assert (net.push_table()["server_ns"] // MS).tolist() == [10, 12]


def test_base_station_outage_drops_new_and_in_flight_messages(env):
    net = build(env, base_station_outages_s=((0.1, 0.2),), **EXACT)
    (ue,) = place(net, [(0.0, 0.0)], offsets=[0])
    at(env, 95 * MS, lambda: net.push(ue, b"in flight"))  # would reach the eNB at 113 ms
    at(env, 150 * MS, lambda: net.push(ue, b"during"))
    at(env, 250 * MS, lambda: net.push(ue, b"after"))
    env.run(until=400 * MS)
    table = net.push_table()
    assert table["outcome"].tolist() == ["base station down", "base station down", "delivered"]
    assert table["end_ns"].tolist()[:2] == [100 * MS, 150 * MS]


def test_base_station_outage_added_at_run_time_drops_a_queued_response(env, exact_net):
    a, b = place(exact_net, [(0.0, 0.0)] * 2, offsets=[0, 0])
    exact_net.push(a, b"x")
    at(env, 40 * MS, lambda: exact_net.pull(b))  # response reaches the eNB at 54 ms, would be delivered at 59 ms
    at(env, 52 * MS, lambda: exact_net.lte.add_base_station_outage(54 * MS + 500_000, 60 * MS))
    env.run(until=200 * MS)
    pulls = exact_net.pull_table()
    assert pulls["outcome"].tolist() == ["base station down"]
    assert pulls["end_ns"].tolist() == [54 * MS + 500_000]


def test_server_outage_fails_pushes_and_pulls_and_forgets_what_it_had(env):
    net = build(env, relay=RelayConfig(outages_s=((0.1, 0.2),)), **EXACT)
    a, b = place(net, [(0.0, 0.0)] * 2, offsets=[0, 0])
    net.push(a, b"before")  # at the server at 10 ms
    at(env, 95 * MS, lambda: net.pull(b))  # at the server at 110 ms
    at(env, 150 * MS, lambda: net.push(a, b"during"))
    at(env, 250 * MS, lambda: net.pull(b))  # the server restarted empty: "before" is not served as fresh
    env.run(until=500 * MS)
    assert net.push_table()["outcome"].tolist() == ["delivered", "server down"]
    pulls = net.pull_table()
    assert pulls["outcome"].tolist() == ["server down", "delivered"]
    assert pulls["n_messages"].tolist() == [0, 0]
    assert net.push_table()["server_ns"][1] == -1


def test_removing_a_ue_ends_its_messages_with_ue_removed(env, exact_net):
    a, b = place(exact_net, [(0.0, 0.0)] * 2, offsets=[0, 0])
    exact_net.push(a, b"x")
    at(env, 20 * MS, lambda: exact_net.pull(b))  # response would reach b at 39 ms
    at(env, 41 * MS, lambda: (exact_net.push(b, b"queued"), exact_net.pull(b)))  # waiting for the SR at 50 ms
    at(env, 42 * MS, lambda: exact_net.lte.remove_ue(1))
    env.run(until=200 * MS)
    pushes, pulls = exact_net.push_table(), exact_net.pull_table()
    assert pushes["outcome"].tolist() == ["delivered", "ue removed"]
    assert pulls["outcome"].tolist() == ["delivered", "ue removed"]
    assert pulls["end_ns"][1] == 42 * MS
    with pytest.raises(ValueError, match="removed"):
        exact_net.push(b, b"late")
    again = exact_net.lte.add_ue(1)  # the id may come back as a new vehicle
    assert again is not b


def test_a_response_for_a_departed_ue_is_dropped(env, exact_net):
    a, b = place(exact_net, [(0.0, 0.0)] * 2, offsets=[0, 0])
    exact_net.push(a, b"x")
    got = []
    exact_net.on_delivery[b] = got.append
    at(env, 20 * MS, lambda: exact_net.pull(b))  # served at 30 ms, delivered at 39 ms
    at(env, 35 * MS, lambda: exact_net.lte.remove_ue(1))
    env.run(until=200 * MS)
    assert got == []
    assert exact_net.pull_table()["outcome"].tolist() == ["ue removed"]


def _scenario(seed: int, actions: list[tuple[int, int, str]], n_ues: int = 6) -> simpy.Environment:
    env = simpy.Environment()
    net = build(env, seed=seed, base_station_outages_s=((0.3, 0.35),), ul_bler=0.3, dl_bler=0.3,
                relay=RelayConfig(outages_s=((0.6, 0.65),)))
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-1200, 1200, (n_ues, 2))
    place(net, [tuple(p) for p in xy])
    present = set(range(n_ues))

    def act(ue_id: int, what: str) -> None:
        if what == "leave":
            if ue_id in present:
                net.lte.remove_ue(ue_id)
                present.discard(ue_id)
        elif what == "move":
            net.lte.set_positions(np.array([ue_id]), rng.uniform(-1200, 1200, (1, 2)))
        elif ue_id in present and what == "push":
            net.push(net.lte.ue(ue_id), b"p" * 250)
        elif ue_id in present:
            net.pull(net.lte.ue(ue_id))

    for t_ms, ue_id, what in sorted(actions):
        at(env, t_ms * MS, lambda u=ue_id % n_ues, w=what: act(u, w))
    env.run(until=2000 * MS)
    env.net = net  # type: ignore[attr-defined]
    return env


actions = st.lists(st.tuples(st.integers(0, 1000), st.integers(0, 5),
                             st.sampled_from(["push", "push", "pull", "pull", "move", "leave"])),
                   min_size=1, max_size=60)


@given(actions=actions, seed=st.integers(0, 2**16))
@settings(max_examples=40, deadline=None)
def test_every_message_ends_with_a_reason_and_nothing_arrives_before_it_was_sent(actions, seed):
    net = _scenario(seed, actions).net  # type: ignore[attr-defined]
    pushes, pulls, rows = net.push_table(), net.pull_table(), net.delivery_table()
    assert "pending" not in set(pushes["outcome"]) | set(pulls["outcome"])
    assert np.all(pushes["end_ns"] >= pushes["push_ns"]) and np.all(pulls["end_ns"] >= pulls["pull_ns"])
    ok = pushes["outcome"] == "delivered"
    assert np.all(pushes["push_ns"][ok] < pushes["enb_ns"][ok])
    assert np.all(pushes["enb_ns"][ok] < pushes["server_ns"][ok])
    answered = pulls["outcome"] == "delivered"
    assert np.all(pulls["pull_ns"][answered] < pulls["served_ns"][answered])
    assert np.all(pulls["served_ns"][answered] < pulls["delivered_ns"][answered])
    assert rows["age_ns"].size == pulls["n_messages"][answered].sum()
    assert np.all(rows["push_ns"] < rows["server_ns"]) and np.all(rows["server_ns"] <= rows["served_ns"])
    assert np.all(rows["served_ns"] < rows["delivered_ns"]) and np.all(rows["pull_ns"] < rows["served_ns"])
    assert np.all(rows["sender"] != rows["receiver"])


def test_same_seed_same_records_bit_for_bit():
    acts = [(t, t % 6, ("push", "pull", "move")[t % 3]) for t in range(0, 1000, 7)] + [(500, 2, "leave")]
    first, second, other = (_scenario(s, acts).net for s in (42, 42, 43))  # type: ignore[attr-defined]
    differs = False
    for table in ("push_table", "pull_table", "delivery_table"):
        a, b, c = getattr(first, table)(), getattr(second, table)(), getattr(other, table)()
        assert a.keys() == b.keys()
        assert all(np.array_equal(a[k], b[k]) for k in a)
        differs |= not all(np.array_equal(a[k], c[k]) for k in a)
    assert differs
    assert first.push_table()["outcome"].size > 40
