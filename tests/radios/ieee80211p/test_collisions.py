"""Collisions, hidden terminals, carrier sense range and the energy-detect threshold."""

from __future__ import annotations

import numpy as np
import simpy

from radios.ieee80211p.frames import Reason
from radios.ieee80211p.phy import airtime_ns

from .conftest import delay_ns, fixed_backoffs, line, receptions_at, send_at

AIRTIME = airtime_ns(200, 6.0)


def test_simultaneous_starts_collide_at_a_node_between_them(env: simpy.Environment) -> None:
    medium, (a, _b, c) = line(env, [0.0, 100.0, 200.0])
    send_at(env, a, 0)
    send_at(env, c, 0)
    env.run()
    assert medium.records.transmissions()["tx_start_ns"].tolist() == [0, 0]
    at_b = receptions_at(medium, 1)
    # equal powers: B locks on one, the other is interference at 0 dB SINR; neither gets through
    assert sorted(at_b["reason"].tolist()) == [Reason.RECEIVER_BUSY, Reason.SINR]
    assert np.nanmax(at_b["sinr_db"]) < 0.1


def test_hidden_terminals_collide_and_do_not_defer(env: simpy.Environment) -> None:
    # exponent 3: sensitivity reached up to ~109 m; A and C, 200 m apart, cannot sense each other
    medium, (a, _b, c) = line(env, [0.0, 100.0, 200.0], exponent=3.0)
    send_at(env, a, 0)
    send_at(env, c, 100_000)  # A is on air, but C senses an idle medium: it does not defer
    env.run()
    tx = medium.records.transmissions()
    assert tx["tx_start_ns"].tolist() == [0, 100_000]
    at_b = receptions_at(medium, 1)
    assert at_b["reason"].tolist() == [Reason.SINR, Reason.RECEIVER_BUSY]
    at_c = receptions_at(medium, 2)
    assert at_c["reason"].tolist() == [Reason.BELOW_SENSITIVITY]


def test_a_node_out_of_carrier_sense_range_sends_at_once(env: simpy.Environment) -> None:
    medium, (a, b) = line(env, [0.0, 3000.0])  # -89.4 dBm at 3 km: below sensitivity and CCA
    send_at(env, a, 0)
    send_at(env, b, 50_000)
    env.run()
    assert medium.records.transmissions()["tx_start_ns"].tolist() == [0, 50_000]
    assert receptions_at(medium, 1)["reason"].tolist() == [Reason.BELOW_SENSITIVITY]


def test_a_node_in_range_defers(env: simpy.Environment) -> None:
    medium, (a, b) = line(env, [0.0, 1000.0])
    fixed_backoffs(medium, [0, 2, 0])
    send_at(env, a, 0)
    send_at(env, b, 50_000)
    env.run()
    assert medium.records.transmissions()["tx_start_ns"][1] == delay_ns(1000.0) + AIRTIME + 110_000 + 26_000


def test_weak_signals_whose_sum_reaches_the_cca_threshold_make_busy(env: simpy.Environment) -> None:
    # Sensitivity -60 dBm: nothing is locked on. A and C, 90 m from B, reach it at -66.95 dBm each: below
    # the -65 dBm threshold alone, -63.94 dBm together. B is busy exactly while both are on air there.
    medium, (a, b, c) = line(env, [0.0, 90.0, 180.0], sensitivity_dbm=-60.0)
    fixed_backoffs(medium, [0, 0, 3, 0])
    send_at(env, a, 0)
    send_at(env, c, 200_000)  # C hears A at -72.97 dBm: idle, sends at once
    send_at(env, b, 300_000)  # both signals at B: busy until A's frame ends there
    env.run()
    tx = medium.records.transmissions()
    assert tx["tx_start_ns"].tolist()[:2] == [0, 200_000]
    a_end_at_b = delay_ns(90.0) + AIRTIME
    assert tx["tx_start_ns"][2] == a_end_at_b + 110_000 + 3 * 13_000
    overlap = a_end_at_b - (200_000 + delay_ns(90.0))
    busy = medium.channel_busy_ratio()
    assert busy["node_id"].tolist() == [0, 1, 2]
    assert busy["busy_ns"][1] == overlap + AIRTIME  # the overlap, then its own transmission


def test_one_signal_above_the_threshold_is_busy_even_when_not_locked(env: simpy.Environment) -> None:
    medium, (a, _b, _c) = line(env, [0.0, 50.0, 100.0], sensitivity_dbm=-60.0)  # -61.84 / -67.86 dBm
    send_at(env, a, 0)
    env.run()
    assert receptions_at(medium, 1)["reason"].tolist() == [Reason.BELOW_SENSITIVITY]
    busy = medium.channel_busy_ratio()
    assert busy["busy_ns"].tolist() == [AIRTIME, AIRTIME, 0]
    assert busy["observed_ns"].tolist() == [env.now] * 3  # from joining (at 0) to now
    assert busy["busy_ratio"].tolist() == [AIRTIME / env.now, AIRTIME / env.now, 0.0]
