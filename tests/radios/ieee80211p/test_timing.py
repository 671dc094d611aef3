"""Exact channel-access and reception timing in integer nanoseconds (EDCA, 10.22.2)."""

from __future__ import annotations

import simpy

from radios.ieee80211p.constants import SIFS_NS, SLOT_NS
from radios.ieee80211p.frames import AccessCategory, Reason
from radios.ieee80211p.phy import airtime_ns

from .conftest import delay_ns, fixed_backoffs, line, receptions_at, send_at

AIFS_BE = SIFS_NS + 6 * SLOT_NS
AIRTIME = airtime_ns(200, 6.0)  # 360 us


def test_idle_medium_broadcast_starts_at_enqueue_ends_after_delay_and_airtime(env: simpy.Environment) -> None:
    medium, radios = line(env, [0.0, 100.0])
    heard = []
    radios[1].on_receive = lambda frame, power_dbm, time_ns: heard.append((frame.frame_id, time_ns, env.now))
    send_at(env, radios[0], 1_000_000)
    env.run()
    tx = medium.records.transmissions()
    assert tx["tx_start_ns"].tolist() == [1_000_000]
    assert tx["airtime_ns"].tolist() == [360_000]
    rx = receptions_at(medium, 1)
    assert rx["reason"].tolist() == [Reason.DECODED]
    assert rx["rx_start_ns"].tolist() == [1_000_000 + delay_ns(100.0)]
    assert rx["rx_end_ns"].tolist() == [1_000_000 + delay_ns(100.0) + 360_000]
    assert heard == [(0, 1_000_000 + 334 + 360_000, 1_000_000 + 334 + 360_000)]


def test_frame_enqueued_on_a_busy_medium_waits_for_aifs_and_a_slot_boundary(env: simpy.Environment) -> None:
    medium, radios = line(env, [0.0, 100.0])
    windows = fixed_backoffs(medium, [0, 7, 0])
    send_at(env, radios[0], 0)
    send_at(env, radios[1], 50_000)  # the medium at node 1 is busy with node 0's frame
    env.run()
    busy_end = delay_ns(100.0) + AIRTIME
    starts = medium.records.transmissions()["tx_start_ns"].tolist()
    assert starts == [0, busy_end + AIFS_BE + 7 * SLOT_NS]
    assert windows[1] == 15  # drawn in [0, CWmin(BE)]


def test_backoff_freezes_while_busy_and_resumes_after_aifs(env: simpy.Environment) -> None:
    # A at 0 m sends; B at 100 m gets a frame while busy and counts 5 slots after A's frame; C at 200 m,
    # which has been idle long enough, sends at once when B has counted 2 of them; B resumes after C.
    medium, (a, b, c) = line(env, [0.0, 100.0, 200.0])
    fixed_backoffs(medium, [0, 5, 0, 0])
    send_at(env, a, 0)
    send_at(env, b, 10_000)
    idle_at_b = delay_ns(100.0) + AIRTIME
    c_start = idle_at_b + AIFS_BE + 2 * SLOT_NS + SLOT_NS // 2 - delay_ns(100.0)  # reaches B mid third slot
    send_at(env, c, c_start)
    env.run()
    tx = medium.records.transmissions()
    assert dict(zip(tx["sender"].tolist(), tx["tx_start_ns"].tolist(), strict=True)) == {
        0: 0, 2: c_start, 1: c_start + delay_ns(100.0) + AIRTIME + AIFS_BE + 3 * SLOT_NS}


def test_post_transmission_backoff_delays_the_next_frame(env: simpy.Environment) -> None:
    medium, radios = line(env, [0.0, 100.0])
    fixed_backoffs(medium, [4, 0, 0])
    send_at(env, radios[0], 0)
    send_at(env, radios[0], AIRTIME + AIFS_BE + SLOT_NS)  # medium idle, but the post-backoff still runs
    send_at(env, radios[0], 5_000_000)  # long after: post-backoff over, idle medium: at once
    env.run()
    starts = medium.records.transmissions()["tx_start_ns"].tolist()
    assert starts == [0, AIRTIME + AIFS_BE + 4 * SLOT_NS, 5_000_000]


def test_higher_access_category_wins_an_internal_collision(env: simpy.Environment) -> None:
    medium, radios = line(env, [0.0, 100.0])
    windows = fixed_backoffs(medium, [0, 0, 1, 3, 2, 0, 0])
    send_at(env, radios[0], 0)
    send_at(env, radios[1], 20_000, ac=AccessCategory.VI)  # VI: 0 slots after AIFS[VI] = 32 + 3 * 13 us
    send_at(env, radios[1], 20_000, ac=AccessCategory.VO)  # VO: 1 slot after AIFS[VO] = 32 + 2 * 13 us
    env.run()
    tx = medium.records.transmissions()
    idle = delay_ns(100.0) + AIRTIME
    boundary = idle + SIFS_NS + 3 * SLOT_NS  # both counters reach 0 here
    assert tx["ac"].tolist() == [AccessCategory.BE, AccessCategory.VO, AccessCategory.VI]
    assert tx["tx_start_ns"][1] == boundary
    # draws: BE post-backoff, VI, VO, then at the collision VI again with CW doubled to 15, VO's post-backoff
    assert windows[:5] == [15, 7, 3, 15, 3]
    vo_end = boundary + AIRTIME
    assert tx["tx_start_ns"][2] == vo_end + SIFS_NS + 3 * SLOT_NS + 3 * SLOT_NS
    assert windows[5] == 7  # after VI's transmission its CW is back to CWmin (broadcast: no retry)


def test_transmitting_node_hears_nothing(env: simpy.Environment) -> None:
    medium, (a, b) = line(env, [0.0, 100.0])
    send_at(env, a, 0)
    send_at(env, b, 0)
    env.run()
    rx = medium.records.receptions()
    assert sorted(rx["reason"].tolist()) == [Reason.TRANSMITTING, Reason.TRANSMITTING]


def test_a_transmission_inside_an_already_known_busy_period_still_restarts_the_counter(
        env: simpy.Environment) -> None:
    # B and A sit together and reach 0 at the same boundary; B goes on air first and its signal makes A
    # busy by energy alone (sensitivity -20 dBm: no lock), so A's own frame adds nothing to the busy
    # period A already knows of. A's post-transmission backoff must still be timed, or its second frame
    # would wait forever.
    medium, (c, b, a) = line(env, [0.0, 50.0, 50.0], sensitivity_dbm=-20.0)  # C: -61.8 dBm there, busy
    fixed_backoffs(medium, [0, 3, 3, 0, 0, 0, 0])
    send_at(env, c, 0)
    send_at(env, b, 10_000)
    send_at(env, a, 10_000)
    send_at(env, a, 10_001)
    env.run()
    tx = medium.records.transmissions()
    boundary = delay_ns(50.0) + AIRTIME + AIFS_BE + 3 * SLOT_NS
    assert tx["sender"].tolist() == [0, 1, 2, 2]
    assert tx["tx_start_ns"].tolist()[1:3] == [boundary, boundary]
    assert tx["tx_start_ns"][3] == boundary + AIRTIME + AIFS_BE  # after A's post-backoff of 0 slots
