"""Hypothesis properties of the whole radio against brute-force oracles computed from the records.

Random small scenarios (nodes on a line, bursts of frames at nearly the same instants so that frames
cross each other in flight, a node that may leave) are simulated; then, per node and one signal at a
time, simple loops recompute what the batched, vectorised medium decided: which frame each receiver
locked on and why the others were lost, the minimum SINR of every locked frame, that every
transmission found the medium idle for AIFS and started on a slot boundary of the idle period (or
at once), and the busy time. Every frame must be accounted for at every in-range node.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import simpy
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from radios.ieee80211p.constants import PREAMBLE_NS, SIFS_NS, SLOT_NS
from radios.ieee80211p.frames import AccessCategory, Reason
from radios.ieee80211p.medium import Medium
from radios.ieee80211p.phy import noise_floor_dbm
from radios.units import dbm_to_mw

from .conftest import config, delay_ns

AIFS = [SIFS_NS + aifsn * SLOT_NS for aifsn in (9, 6, 3, 2)]
CCA_MW = float(dbm_to_mw(-65.0))
NOISE_MW = float(dbm_to_mw(noise_floor_dbm(7.0)))


@st.composite
def scenarios(draw, dense: bool = False):
    """A few nodes on up to 2.5 km, or (dense) up to 10 nodes crowded on 800 m with many frames."""
    n = draw(st.integers(5, 10) if dense else st.integers(2, 6))
    span_dm = 8_000 if dense else 25_000
    xs = draw(st.lists(st.integers(0, span_dm).map(lambda d: d / 10), min_size=n, max_size=n))
    anchors = draw(st.lists(st.integers(0, 3_000_000), min_size=1, max_size=6 if dense else 4))
    sends = draw(st.lists(st.tuples(st.integers(0, n - 1), st.sampled_from(anchors), st.integers(0, 4_000),
                                    st.sampled_from(list(AccessCategory)), st.integers(0, 400)),
                          min_size=10 if dense else 1, max_size=40 if dense else 14))
    leaver = draw(st.one_of(st.none(), st.tuples(st.integers(0, n - 1), st.integers(0, 3_500_000))))
    return {"xs": xs, "sends": sends, "leaver": leaver, "exponent": draw(st.sampled_from([2.0, 2.5, 3.0])),
            "sensitivity_dbm": draw(st.sampled_from([-89.0, -60.0])),  # -60: nothing below -60 dBm locks,
            # so sums of signals below the -65 dBm CCA threshold alone decide more often
            "fading": draw(st.sampled_from([0.0, 1.0, 3.0])), "seed": draw(st.integers(0, 2**16))}


def simulate(s):
    env = simpy.Environment()
    radio_config = config(exponent=s["exponent"], nakagami_m=s["fading"],
                          sensitivity_dbm=s["sensitivity_dbm"])
    medium = Medium(env, np.random.SeedSequence(s["seed"]), radio_config)
    radios = [medium.add_radio(i, (x, 0.0)) for i, x in enumerate(s["xs"])]
    frames, deliveries, removed, sent_before = [], [], {}, {}

    def on_delivery(frame, ids, _power_dbm, rx_end_ns):
        deliveries.append((frame.frame_id, ids.tolist(), rx_end_ns.tolist(), env.now))

    medium.on_delivery = on_delivery

    def send(radio, at, ac, size):
        yield env.timeout(at)
        if not radio.removed:
            frames.append(radio.send(bytes(size), ac))

    for node, anchor, jitter, ac, size in s["sends"]:
        env.process(send(radios[node], anchor + jitter, ac, size))
    if s["leaver"] is not None:
        node, at = s["leaver"]

        def leave():
            yield env.timeout(at)
            medium.remove_radio(node)
            removed[node] = env.now
            sent_before[node] = len(medium.records.transmissions()["frame_id"])
        env.process(leave())
    env.run()
    return medium, frames, deliveries, removed, sent_before


def busy_intervals(signals, own_tx):
    """Exact busy set of one node: own transmissions, locked frames, energy at or above the threshold."""
    events = []
    for start, end, power, locked in signals:
        events += [(start, 1, power, locked), (end, 0, -power, -locked)]
    for start, end in own_tx:
        events += [(start, 1, 0.0, 1), (end, 0, 0.0, -1)]
    events.sort(key=lambda e: (e[0], e[1]))  # ends before starts at equal times
    intervals, energy, locks, since = [], 0.0, 0, None
    for time, _, d_energy, d_locks in events:
        energy += d_energy
        locks += d_locks
        busy = locks > 0 or energy >= CCA_MW * (1 - 1e-9)
        if busy and since is None:
            since = time
        elif not busy and since is not None:
            if time > since:
                intervals.append((since, time))
            since = None
    return intervals


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenarios(dense=True))
def test_crowded_scenarios_agree_with_per_node_brute_force(s) -> None:
    test_the_medium_agrees_with_per_node_brute_force.hypothesis.inner_test(s)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenarios())
def test_the_medium_agrees_with_per_node_brute_force(s) -> None:
    medium, frames, deliveries, removed, sent_before = simulate(s)
    tx = medium.records.transmissions()
    rx = medium.records.receptions()
    drops = medium.records.drops()
    xs = s["xs"]

    # every frame sent went on air or was dropped, exactly once
    assert sorted(tx["frame_id"].tolist() + drops["frame_id"].tolist()) == sorted(f.frame_id for f in frames)
    assert set(drops["reason"].tolist()) <= {Reason.NODE_REMOVED, Reason.QUEUE_FULL}

    tx_of = {f: i for i, f in enumerate(tx["frame_id"].tolist())}
    by_node = {n: [] for n in range(len(xs))}
    for i in range(tx["frame_id"].size):
        start = int(tx["tx_start_ns"][i])
        by_node[int(tx["sender"][i])].append((start, start + int(tx["airtime_ns"][i])))
    for intervals in by_node.values():  # no node transmits twice at once
        intervals.sort()
        assert all(a[1] <= b[0] for a, b in itertools.pairwise(intervals))

    # every in-range node present when a frame went on air has exactly one outcome for it, never early
    for i, frame in enumerate(tx["frame_id"].tolist()):
        sender, start = int(tx["sender"][i]), int(tx["tx_start_ns"][i])
        expected = {n for n in range(len(xs)) if n != sender and abs(xs[n] - xs[sender]) <= medium.range_m
                    and sent_before.get(n, math.inf) > i}
        mine = rx["frame_id"] == frame
        assert sorted(rx["receiver"][mine].tolist()) == sorted(expected)
        for n, rx_start, rx_end in zip(rx["receiver"][mine].tolist(), rx["rx_start_ns"][mine].tolist(),
                                       rx["rx_end_ns"][mine].tolist(), strict=True):
            assert rx_start == start + delay_ns(abs(xs[n] - xs[sender]))
            assert rx_end == rx_start + int(tx["airtime_ns"][i])

    # the delivery hook: once per frame decoded somewhere, with exactly the decoders, never before their end
    decoded = rx["reason"] == Reason.DECODED
    expect = {}
    for f, n, end in zip(rx["frame_id"][decoded].tolist(), rx["receiver"][decoded].tolist(),
                         rx["rx_end_ns"][decoded].tolist(), strict=True):
        expect.setdefault(f, []).append((n, end))
    assert sorted(f for f, *_ in deliveries) == sorted(expect)
    for f, ids, ends, called_at in deliveries:
        assert sorted(zip(ids, ends, strict=True)) == sorted(expect[f])
        assert called_at >= max(ends)

    for node in range(len(xs)):
        check_node(medium, node, rx, tx, tx_of, by_node[node], removed.get(node), frames,
                   float(dbm_to_mw(s["sensitivity_dbm"])))


def check_node(medium, node, rx, tx, tx_of, own_tx, removed_at, frames, sensitivity_mw) -> None:
    sender_of = dict(zip(tx["frame_id"].tolist(), tx["sender"].tolist(), strict=True))
    decided_at = {}  # a frame is decided at its end at its farthest receiver
    for f, end in zip(rx["frame_id"].tolist(), rx["rx_end_ns"].tolist(), strict=True):
        decided_at[f] = max(decided_at.get(f, end), end)
    mine = rx["receiver"] == node
    senders = [sender_of[f] for f in rx["frame_id"][mine].tolist()]
    on_air = [tx_of[f] for f in rx["frame_id"][mine].tolist()]  # ties in arrival: who went on air first
    signals = sorted(zip(rx["rx_start_ns"][mine].tolist(), on_air, senders,
                         rx["rx_end_ns"][mine].tolist(),
                         rx["rx_power_dbm"][mine].tolist(), rx["reason"][mine].tolist(),
                         rx["sinr_db"][mine].tolist(), rx["frame_id"][mine].tolist(), strict=True))
    power = [float(dbm_to_mw(p)) for *_, p, _, _, _ in signals]

    # reception decisions, one signal at a time in arrival order (ties: in the order they went on air)
    locked_until, lock = -math.inf, [False] * len(signals)
    for k, ((start, _, _, end, _, reason, _, frame), p) in enumerate(zip(signals, power, strict=True)):
        if removed_at is not None and start > removed_at:
            assert reason == Reason.NODE_REMOVED
            continue
        if p < sensitivity_mw:
            expected = Reason.BELOW_SENSITIVITY
        elif any(ts <= start < te for ts, te in own_tx):
            expected = Reason.TRANSMITTING
        elif start < locked_until:
            expected = Reason.RECEIVER_BUSY
        else:
            lock[k], locked_until = True, end
            gone = removed_at is not None and decided_at[frame] > removed_at
            outcomes = (Reason.NODE_REMOVED,) if gone else (Reason.DECODED, Reason.SINR)
            assert reason in outcomes, (node, start)
            continue
        assert reason == expected, (node, start, reason, expected)

    # minimum SINR over each locked frame after its preamble, from the other signals at this node
    for k, (start, _, _, end, _, reason, sinr_db, _) in enumerate(signals):
        if reason not in (Reason.DECODED, Reason.SINR):
            continue
        window = (start + PREAMBLE_NS, end)
        inside = (a for j, (a, *_) in enumerate(signals) if j != k and window[0] <= a < window[1])
        instants = [window[0], *inside]
        worst = max(sum(power[j] for j, (a, _, _, e, *_) in enumerate(signals) if j != k and a <= t < e)
                    for t in instants)
        assert sinr_db == pytest.approx(10 * math.log10(power[k] / (NOISE_MW + worst)), abs=1e-3)

    # carrier sense before each transmission: AIFS of idle medium, then a slot boundary (or at once)
    sensed = [(a, e, p, int(held)) for (a, _, _, e, *_), p, held in zip(signals, power, lock,
                                                                                      strict=True)]
    enqueued = {f.frame_id: (f.enqueue_ns, int(f.ac)) for f in frames}
    for f, i in tx_of.items():
        if int(tx["sender"][i]) != node:
            continue
        start = int(tx["tx_start_ns"][i])
        before = busy_intervals([x for x in sensed if x[0] < start], [t for t in own_tx if t[0] < start])
        enqueue_ns, ac = enqueued[f]
        gap_start = max([e for _, e in before if e <= start], default=-math.inf)
        assert all(e <= start - AIFS[ac] for _, e in before), (node, start)  # idle for AIFS[ac]
        if start != enqueue_ns:  # not sent at once: on a slot boundary after AIFS
            assert (start - gap_start - AIFS[ac]) % SLOT_NS == 0, (node, start, gap_start)

    # busy time: exact, except idle gaps shorter than the delay spread, which count as busy
    intervals = busy_intervals(sensed, own_tx)
    now = medium.env.now if removed_at is None else removed_at
    exact = sum(max(0, min(e, now) - a) for a, e in intervals if a < now)
    small_gaps = sum(b[0] - a[1] for a, b in itertools.pairwise(intervals)
                     if b[0] - a[1] < delay_ns(medium.range_m) and b[0] < now)
    cbr = medium.channel_busy_ratio()
    busy_ns = int(cbr["busy_ns"][cbr["node_id"].tolist().index(node)])
    assert exact <= busy_ns <= exact + small_gaps
