"""The medium's contract with the vehicle layer: nodes come and go, positions, queues, delivery, records."""

from __future__ import annotations

import numpy as np
import pytest
import simpy

from radios.ieee80211p.frames import AccessCategory, Reason
from radios.ieee80211p.medium import Medium
from radios.ieee80211p.phy import airtime_ns

from .conftest import config, delay_ns, line, receptions_at, send_at

AIRTIME = airtime_ns(200, 6.0)


def test_delivery_hook_sees_every_decoder_once_and_never_early(env: simpy.Environment) -> None:
    medium, radios = line(env, [0.0, 100.0, 400.0, 900.0])
    calls = []

    def on_delivery(frame, receivers, rx_power_dbm, rx_end_ns):
        calls.append((frame.payload, receivers.tolist(), rx_power_dbm.tolist(), rx_end_ns.tolist(), env.now))

    medium.on_delivery = on_delivery
    payload = b"awareness message"
    radios[1].send(payload)
    env.run()
    [(got, receivers, power_dbm, rx_end, called_at)] = calls
    assert got is payload
    assert receivers == [0, 2, 3]
    assert rx_end == [delay_ns(d) + airtime_ns(len(payload), 6.0) for d in (100.0, 300.0, 800.0)]
    assert called_at == max(rx_end)  # at the last in-range receiver's end, after every decoder's own end
    expected_dbm = [20 - 47.86 - 20 * np.log10(d) for d in (100.0, 300.0, 800.0)]
    assert power_dbm == pytest.approx(expected_dbm, abs=1e-9)


def test_per_radio_callback_gets_its_own_exact_end_time(env: simpy.Environment) -> None:
    _medium, radios = line(env, [0.0, 100.0, 900.0])
    heard = {}
    for radio in radios:
        radio.on_receive = lambda _f, _p, t, node=radio.node_id: heard.setdefault(node, (t, env.now))
    radios[0].send(bytes(200))
    env.run()
    assert heard == {1: (delay_ns(100.0) + AIRTIME, delay_ns(900.0) + AIRTIME),
                     2: (delay_ns(900.0) + AIRTIME, delay_ns(900.0) + AIRTIME)}


def test_queue_bound_drops_and_replace_key_replaces_in_place(env: simpy.Environment) -> None:
    medium, (a, b) = line(env, [0.0, 100.0], queue_length=2)
    send_at(env, a, 0)  # on air: B's frames queue behind its busy medium
    for i, key in enumerate(["x", None, "x", None]):
        send_at(env, b, 10_000 + i, payload=bytes([i]) * 50, replace_key=key)
    env.run()
    drops = medium.records.drops()
    assert list(zip(drops["frame_id"].tolist(), drops["reason"].tolist(), strict=True)) == [
        (1, Reason.REPLACED), (4, Reason.QUEUE_FULL)]
    sent = medium.records.transmissions()
    assert sent["frame_id"].tolist() == [0, 3, 2]  # the replacement kept the replaced frame's place
    records = medium.records  # the running totals tell the same as the rows
    assert records.drop_counts() == {"REPLACED": 1, "QUEUE_FULL": 1}
    assert (records.frames_on_air, records.bytes_on_air) == (3, int(sent["payload_bytes"].sum()))
    delays = sent["tx_start_ns"] - sent["enqueue_ns"]
    assert (records.access_delay().count, records.access_delay().sum_ns) == (3, int(delays.sum()))


def test_frames_still_queued_when_the_run_stops_are_counted_pending(env: simpy.Environment) -> None:
    medium, (a, b) = line(env, [0.0, 100.0])
    send_at(env, a, 0)  # on air: B's frames queue behind its busy medium
    for i in range(3):
        send_at(env, b, 10_000 + i, payload=bytes([i]) * 50)
    env.run(until=20_000)  # A's frame lasts longer than this
    assert medium.queued_frames() == 3
    assert len(medium.records.transmissions()["frame_id"]) == 1 and len(medium.records.drops()["frame_id"]) == 0
    env.run()
    assert medium.queued_frames() == 0 and len(medium.records.transmissions()["frame_id"]) == 4


def test_a_leaving_node_drops_its_queue_abandons_receptions(env: simpy.Environment) -> None:
    medium, (a, b, c) = line(env, [0.0, 100.0, 200.0])
    send_at(env, a, 0)
    send_at(env, b, 10_000)  # queued behind A's frame
    send_at(env, c, 20_000)

    def leave():
        yield env.timeout(100_000)
        medium.remove_radio(1)  # B: its frame is queued, it is receiving A's
        medium.remove_radio(0)  # A: its frame is on air
    env.process(leave())
    env.run()
    drops = medium.records.drops()
    assert (drops["frame_id"].tolist(), drops["reason"].tolist()) == ([1], [Reason.NODE_REMOVED])
    assert receptions_at(medium, 1)["reason"].tolist() == [Reason.NODE_REMOVED]
    assert receptions_at(medium, 2)["reason"][0] == Reason.DECODED  # A's frame completes physically
    with pytest.raises(RuntimeError, match="node 1 was removed"):
        b.send(b"late")


def test_nodes_join_at_run_time_and_stations_are_reused(env: simpy.Environment) -> None:
    medium = Medium(env, np.random.SeedSequence(3), config(), initial_nodes=2)

    def churn():
        for i in range(12):
            radio = medium.add_radio(i, (10.0 * i, 0.0))
            radio.send(bytes(100))
            yield env.timeout(2_000_000)
            if i >= 2:
                medium.remove_radio(i - 2)
    env.process(churn())
    env.run()
    tx = medium.records.transmissions()
    assert tx["sender"].tolist() == list(range(12))
    rx = medium.records.receptions()
    for frame, sender in zip(tx["frame_id"].tolist(), tx["sender"].tolist(), strict=True):
        heard_by = set(rx["receiver"][rx["frame_id"] == frame].tolist())
        assert heard_by == {n for n in range(max(0, sender - 2), sender) if n != sender}
    assert medium.n_stations <= 4  # two nodes alive at a time, stations reused
    cbr = medium.channel_busy_ratio()
    assert sorted(cbr["node_id"].tolist()) == list(range(12))


def test_positions_are_pushed_and_constant_between_updates(env: simpy.Environment) -> None:
    medium = Medium(env, np.random.SeedSequence(1), config())
    radios = [medium.add_radio(n) for n in (7, 9)]
    medium.set_positions(np.array([7, 9]), np.array([[0.0, 0.0], [0.0, 150.0]]))
    radios[0].send(bytes(200))
    env.run()
    medium.set_positions(np.array([9]), np.array([[0.0, 3000.0]]))
    radios[0].send(bytes(200))
    env.run()
    rx = medium.records.receptions()
    assert rx["distance_m"].tolist() == pytest.approx([150.0, 3000.0])
    assert rx["reason"].tolist() == [Reason.DECODED, Reason.BELOW_SENSITIVITY]
    with pytest.raises(ValueError, match="node 5 has no radio"):
        medium.set_positions(np.array([5]), np.array([[0.0, 0.0]]))


def test_bad_use_is_refused(env: simpy.Environment) -> None:
    medium = Medium(env, np.random.SeedSequence(1), config())
    radio = medium.add_radio(1)
    with pytest.raises(ValueError, match="already has a radio"):
        medium.add_radio(1)
    with pytest.raises(ValueError, match="exceeds"):
        radio.send(bytes(3000))
    with pytest.raises(RuntimeError, match="position was never set"):
        radio.send(bytes(10))
    with pytest.raises(ValueError, match="finite"):
        medium.set_positions(np.array([1]), np.array([[0.0, np.nan]]))


def test_same_seed_same_records_bit_for_bit_and_another_seed_differs() -> None:
    def run(seed: int) -> tuple[dict[str, np.ndarray], ...]:
        env = simpy.Environment()
        medium = Medium(env, np.random.SeedSequence(seed), config(nakagami_m=1.5))
        radios = [medium.add_radio(i, (40.0 * i, 0.0)) for i in range(12)]
        offsets = np.random.default_rng(seed).integers(0, 20_000_000, size=(5, 12))
        for k, row in enumerate(offsets):
            for radio, offset in zip(radios, row, strict=True):
                send_at(env, radio, k * 20_000_000 + int(offset), ac=AccessCategory(k % 4))
        env.run()
        return (medium.records.transmissions(), medium.records.receptions(), medium.channel_busy_ratio())

    first, again, other = run(11), run(11), run(12)
    for a, b in zip(first, again, strict=True):
        assert a.keys() == b.keys()
        for name in a:
            np.testing.assert_array_equal(a[name], b[name])
    assert not np.array_equal(first[1]["rx_power_dbm"], other[1]["rx_power_dbm"])
    assert not np.array_equal(first[0]["tx_start_ns"], other[0]["tx_start_ns"])


def test_records_without_receptions_keep_counts(env: simpy.Environment) -> None:
    medium = Medium(env, np.random.SeedSequence(1), config().__class__(record_receptions=False))
    radios = [medium.add_radio(i, (100.0 * i, 0.0)) for i in range(3)]
    radios[0].send(bytes(50))
    env.run()
    assert medium.records.receptions()["frame_id"].size == 0
    assert medium.records.transmissions()["frame_id"].size == 0 and medium.records.frames_on_air == 1
    assert medium.records.outcome_counts()["DECODED"] == 2
