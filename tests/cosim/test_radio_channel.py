"""The radio channel's batching arithmetic against a plain loop."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cosim.channels import frame_pairs


@given(st.lists(st.tuples(st.integers(0, 5), st.integers(1, 4)), min_size=1, max_size=8))
@settings(max_examples=100, deadline=None)
def test_frame_pairs_is_every_receiver_with_every_record_of_its_frame(frames):
    fanout = np.array([f for f, _ in frames])
    sizes = np.array([s for _, s in frames])
    expected = []
    r0 = k0 = 0
    for f, s in frames:
        expected += [(r0 + r, k0 + k) for r in range(f) for k in range(s)]
        r0, k0 = r0 + f, k0 + s
    receiver, record = frame_pairs(fanout, sizes)
    assert list(zip(receiver.tolist(), record.tolist(), strict=True)) == expected


def test_obu_types_carry_table_i_technologies_and_the_channel_serves_the_registered_ones() -> None:
    from cosim.obu import OBU_TECHNOLOGIES, Obu
    from cosim.technologies import TECHNOLOGIES

    assert OBU_TECHNOLOGIES == {Obu.DSRC: ("80211p",), Obu.CELLULAR: ("lte",), Obu.DUAL: ("80211p", "lte")}
    assert list(TECHNOLOGIES) == ["80211p", "lte"]  # the order of sends, deliveries and metrics
    assert {t for techs in OBU_TECHNOLOGIES.values() for t in techs} <= set(TECHNOLOGIES)


def _two_vehicles_10_m_apart(env, scenario: str):
    from cosim.appconfig import CommConfig
    from cosim.kinematics import Kinematics
    from cosim.radio_channel import RadioChannel

    channel = RadioChannel(env, CommConfig(scenario=scenario), 0, 100_000_000, 1_000_000_000)
    slots = np.array([0, 1])
    channel.attach(slots, slots)
    kin = Kinematics(time_ns=0, ids=("a", "b"), x_m=np.array([0.0, 10.0]), y_m=np.zeros(2),
                     speed_m_s=np.zeros(2), accel_m_s2=np.zeros(2), heading_deg=np.zeros(2), lane=("e_0", "e_0"),
                     edge=("e", "e"), leader=("b", ""), leader_gap_m=np.array([5.0, np.inf]))
    channel.move(kin, slots, slots)
    return channel, slots


def _q_message(entries: int, most_visits: int):
    """Vehicle 0's frame with `entries` Q-entries (entry i visited i + 1 times, the last `most_visits`),
    vehicle 1's without."""
    from cosim.awareness import MESSAGE, Frames, QTables

    rows = np.zeros(2, MESSAGE)
    rows["sender_id"] = [0, 1]
    rows["timestamp_ns"] = [10, 20_000_000]  # apart: the first frame's airtime is ~3 ms
    visits = np.arange(1, entries + 1)
    visits[-1] = most_visits
    return Frames.own(rows, QTables(np.zeros(entries, np.int64), np.arange(entries), np.ones(entries), visits))


@pytest.mark.parametrize(("most_visits", "carried"), [(10, 280), (70_000, 224)])
def test_an_80211p_frame_carries_the_most_visited_q_entries_that_fit_one_msdu(env, most_visits, carried) -> None:
    """51 B of record and 4 of count leave an MSDU (2296 B of payload) room for 280 entries of 8 B, or of
    224 of 10 B once a visit count needs 32 bits."""
    from cosim.awareness import Frames
    from cosim.codec import encode
    from cosim.knowledge import Route
    from radios.ieee80211p.constants import MAX_PAYLOAD_BYTES

    channel, slots = _two_vehicles_10_m_apart(env, "scenario2")  # all 802.11p
    message = _q_message(300, most_visits)
    channel.exchange(0, slots, message)
    env.run(until=50_000_000)
    (delivered,) = channel.drain()
    assert delivered.path.tolist() == [Route.DIRECT_80211P] * 2 and delivered.receiver.tolist() == [1, 0]
    assert delivered.messages.rows["sender_id"].tolist() == [0, 1]
    q = delivered.messages.q
    assert q.row.tolist() == [0] * carried  # vehicle 1's message carries none
    assert q.visits.size == carried
    assert set(q.visits.tolist()) == set(sorted(message.q.visits.tolist())[-carried:])  # the most visited
    size = len(encode(Frames.own(message.rows[:1], q))[0])
    assert size <= MAX_PAYLOAD_BYTES < size + (8 if most_visits <= 0xFFFF else 10)  # no room for one more


def test_a_cellular_push_carries_every_q_entry_asked_for(env) -> None:
    """One push is one PDCP SDU (up to 8188 octets, 3GPP TS 36.323 4.3.1): 300 entries travel whole."""
    channel, slots = _two_vehicles_10_m_apart(env, "scenario1")  # all LTE
    channel.exchange(0, slots, _q_message(300, 10))
    env.run(until=2_000_000_000)  # a pull after the push
    (delivered,) = channel.drain()
    assert delivered.messages.rows["sender_id"].tolist() == [0] and delivered.receiver.tolist() == [1]
    assert delivered.messages.q.visits.size == 300


@given(st.lists(st.tuples(st.lists(st.tuples(st.integers(0, 3), st.booleans()), min_size=1, max_size=4),
                          st.integers(1, 3)), min_size=1, max_size=6))
@settings(max_examples=60, deadline=None)
def test_a_drain_parses_each_distinct_payload_once_and_pairs_every_receiver_with_every_row(arrivals):
    """Arrivals of payloads (some repeated, some pushed whole by a relay) against a plain expansion: the
    (receiver, row, relayed) of every pair, in order."""
    import simpy

    from cosim.awareness import MESSAGE, Frames
    from cosim.codec import encode
    from cosim.technologies.base import Arrival

    rows = np.zeros(6, MESSAGE)
    rows["sender_id"] = np.arange(6)
    rows["timestamp_ns"] = 1000 + np.arange(6)
    relayed = np.array([False, False, True, False, True, True])  # frames [0], [1, 2], [3, 4, 5]
    payloads = encode(Frames(rows, relayed)) + encode(Frames.own(rows[:1]))  # 3: the same bytes as 0
    channel, _ = _two_vehicles_10_m_apart(simpy.Environment(), "scenario3")
    given_arrivals, expected = [], []
    for which, fanout in arrivals:
        receivers = np.arange(len(expected) + 10, len(expected) + 10 + fanout)
        given_arrivals.append(Arrival([payloads[p] for p, _ in which], receivers, receivers * 7,
                                      np.array([whole for _, whole in which])))
        carried = [(r, whole or bool(relayed[r])) for p, whole in which for r in ((0,), (1, 2), (3, 4, 5), (0,))[p]]
        expected += [(int(node), row, path) for node in receivers for row, path in carried]
    parsed, receiver, record, pair_relayed = channel._pairs(given_arrivals)
    nodes = np.concatenate([a.receivers for a in given_arrivals])[receiver]
    got = list(zip(nodes.tolist(), parsed.rows["sender_id"][record].tolist(), pair_relayed.tolist(), strict=True))
    assert got == expected
    assert parsed.rows.size == sum(len(((0,), (1, 2), (3, 4, 5), (0,))[p]) for p in
                                   {p if p != 3 else 0 for which, _ in arrivals for p, _ in which})
