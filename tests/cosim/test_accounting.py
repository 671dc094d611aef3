"""Every awareness message gets one outcome: sent = the sum of the outcomes, per level and path, over whole runs."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
import simpy

from cosim.accounting import PENDING, entries, unbalanced
from cosim.appconfig import CommConfig, mode_preset
from cosim.awareness import MESSAGE, Frames
from cosim.kernel import KernelConfig
from cosim.radio_channel import RadioChannel
from cosim.runconfig import RunConfig
from cosim.safety import SafetyConfig
from cosim.simulation import run
from radios.lte.config import LteConfig
from radios.relay import RelayConfig


def _v2x(sim_time_s: float, seed: int, **comm: object) -> RunConfig:
    preset, app = mode_preset("v2x")
    return RunConfig(kernel=KernelConfig(sim_time_s=sim_time_s), seed=seed, comm=replace(preset, **comm), app=app)


@pytest.fixture(scope="module")
def faulty_run(scenario_cache):
    """A 60 s V2X run with the relay server down for 5 s and every base station for 2 s."""
    config = _v2x(60.0, 3, lte=LteConfig(base_station_outages_s=((35.0, 37.0),)),
                  relay_server=RelayConfig(outages_s=((20.0, 25.0),)))
    return run(config, cache_dir=scenario_cache).metrics


def test_every_message_of_a_v2x_run_has_one_outcome_at_every_level(faulty_run) -> None:
    acc = faulty_run["accounting"]
    names = [name for name, _ in entries(acc)]
    assert names == ["application_sends", "transport.ieee80211p_frames", "transport.lte_pushes",
                     "transport.lte_pulls", "transport.relay_server", "relays.relayed_to_80211p",
                     "relays.relayed_to_lte",
                     "application_deliveries.direct_80211p", "application_deliveries.cellular",
                     "application_deliveries.relayed"]
    assert unbalanced(acc) == []
    assert all(e["sent"] > 0 for _, e in entries(acc))


def test_the_levels_agree_with_the_radios_records(faulty_run) -> None:
    acc, deliveries = faulty_run["accounting"], faulty_run["accounting"]["application_deliveries"]
    # every decoded (frame, receiver) pair carries one direct message; every message a pull carried, one cellular
    assert deliveries["direct_80211p"]["sent"] == faulty_run["ieee80211p"]["reception_outcomes"]["DECODED"]
    assert deliveries["cellular"]["sent"] == faulty_run["lte"]["message_age_at_delivery"]["count"]
    for path in ("direct_80211p", "cellular", "relayed"):
        assert deliveries[path]["delivered"] == faulty_run["latency_by_path"][path]["count"]
    sends = acc["application_sends"]
    assert sends[PENDING] > 0  # the last update's messages, due after the end
    carried = acc["transport"]["ieee80211p_frames"]["sent"] + acc["transport"]["lte_pushes"]["sent"]
    assert sends["to radios"] <= carried <= 2 * sends["to radios"]  # over one radio or both


def test_outages_and_relays_lose_messages_under_their_own_reasons(faulty_run) -> None:
    transport = faulty_run["accounting"]["transport"]
    assert transport["lte_pushes"].get("server down", 0) > 0 and transport["lte_pulls"].get("server down", 0) > 0
    assert transport["lte_pushes"].get("base station down", 0) > 0
    server = transport["relay_server"]
    assert server["sent"] == transport["lte_pushes"]["delivered"]  # every message the server stored
    assert server["lost in restart"] > 0 and server["replaced unread"] > 0
    relayed = faulty_run["accounting"]["application_deliveries"]["relayed"]
    assert relayed["own message"] > 0  # a relay's piggyback of a sender's message back to that sender


def test_stale_and_over_cap_relay_entries_and_pairs_of_vehicles_that_left_are_counted(scenario_cache) -> None:
    config = _v2x(40.0, 1, relay_max_messages=2)  # a tight cap, a short freshness, crashes (no safety layer)
    config = replace(config, app=replace(config.app, freshness_s=0.15, safety=SafetyConfig(mode="off")))
    acc = run(config, cache_dir=scenario_cache).metrics["accounting"]
    assert unbalanced(acc) == []
    for relay in acc["relays"].values():
        assert relay["over cap"] > 0 and relay["stale"] > 0
    for path in acc["application_deliveries"].values():
        assert path["receiver left"] > 0 and path["sender left"] > 0


def test_a_relay_that_leaves_counts_what_it_had_queued(env: simpy.Environment) -> None:
    channel = RadioChannel(env, CommConfig(scenario="scenario4"), 0, 100_000_000, 1_000_000_000)  # all relay
    channel.attach(np.array([0, 1]), np.array([0, 1]))
    channel.relays["relayed_to_lte"].put(np.array([0]), np.array([1]), np.array([5]), np.zeros(1, MESSAGE))
    channel.detach(np.array([0, 1]))
    assert channel.relays["relayed_to_lte"].counts.relay_left == 1
    assert channel.relays["relayed_to_80211p"].counts.relay_left == 0


def test_a_message_whose_sender_left_before_its_send_time_is_counted(env: simpy.Environment) -> None:
    channel = RadioChannel(env, CommConfig(), 0, 100_000_000, 1_000_000_000)
    channel.attach(np.array([0, 1]), np.array([0, 1]))
    records = np.zeros(2, MESSAGE)
    records["sender_id"] = [0, 1]
    records["timestamp_ns"] = [10, 20]
    channel.exchange(0, np.array([0, 1]), Frames.own(records))
    channel.detach(np.array([0, 1]))
    env.run(until=15)
    assert (channel.generated, channel.sender_left, channel.to_radios) == (2, 1, 0)
    env.run()
    assert (channel.sender_left, channel.to_radios) == (2, 0)


def test_an_entry_that_does_not_add_up_is_reported() -> None:
    tree = {"a": {"sent": 3, "delivered": 2, PENDING: 1}, "b": {"c": {"sent": 2, "delivered": 1}}}
    assert unbalanced(tree) == ["b.c: sent 2, outcomes sum to 1"]


def test_relays_pushing_messages_for_their_senders_balance_and_the_server_keeps_one_copy(scenario_cache) -> None:
    whole = run(_v2x(40.0, 3), cache_dir=scenario_cache).metrics
    split = run(_v2x(40.0, 3, relay_to_server="messages"), cache_dir=scenario_cache).metrics
    acc = split["accounting"]
    assert unbalanced(acc) == []
    copies = acc["transport"]["relay_server_copies"]
    assert copies["stored"] > 0 and copies["superseded"] > 0  # several relays pushed the same message
    # one copy of a message at the server, not one per relay that heard it, and none served back to its sender
    relayed, before = acc["application_deliveries"]["relayed"], whole["accounting"]["application_deliveries"]["relayed"]
    assert 0 < relayed["sent"] < 0.75 * before["sent"]
    assert relayed["own message"] < before["own message"] / 2


def test_a_run_keeping_only_the_delivery_ages_accounts_as_one_keeping_every_row(faulty_run, scenario_cache):
    """The co-simulation's relay server keeps no per-message delivery rows (`record_deliveries=False`,
    vehicles² rows a second); its record must read as if it did."""
    assert CommConfig().relay_server.record_deliveries is False
    config = _v2x(60.0, 3, lte=LteConfig(base_station_outages_s=((35.0, 37.0),)),
                  relay_server=RelayConfig(outages_s=((20.0, 25.0),), record_deliveries=False))
    compact = run(config, cache_dir=scenario_cache).metrics
    assert faulty_run["accounting"]["transport"]["relay_server"]["delivered"] > 0
    for name in ("accounting", "lte", "latency_by_path", "age_of_information"):
        assert json.dumps(compact[name]) == json.dumps(faulty_run[name])  # (NaN as text: a summary of none)
