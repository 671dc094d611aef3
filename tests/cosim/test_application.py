"""The vehicle application on real SUMO: Table I message flows, timing of information, determinism."""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cosim.appconfig import AppConfig, CommConfig, mode_preset
from cosim.kernel import KernelConfig
from cosim.knowledge import NEVER, Route
from cosim.machine import machine
from cosim.obu import Obu
from cosim.runconfig import RunConfig
from cosim.simulation import make_application, make_kernel, run


def _config(sim_time_s: float, seed: int = 0, comm: CommConfig | None = None, app: AppConfig | None = None,
            mode: str = "v2x") -> RunConfig:
    preset_comm, preset_app = mode_preset(mode)
    return RunConfig(kernel=KernelConfig(sim_time_s=sim_time_s), seed=seed, comm=comm or preset_comm,
                     app=app or preset_app)


def _flows(config: RunConfig, cache) -> tuple[Counter, object]:
    """(receiver OBU, sender OBU, path) of every fresh message the learners hold, summed over updates."""
    kernel = make_kernel(config, cache_dir=cache)
    app = make_application(config, kernel)
    seen: Counter = Counter()

    def look(kin) -> None:
        slots = app.fleet.alive_slots()
        if slots.size < 2:
            return
        ts = app.knowledge.timestamp_ns[np.ix_(slots, slots)]
        path = app.knowledge.path[np.ix_(slots, slots)]
        obu = app.channel.obu[slots]
        for i, j in zip(*np.nonzero(ts != NEVER), strict=True):
            seen[(Obu(int(obu[i])), Obu(int(obu[j])), Route(int(path[i, j])))] += 1

    kernel.hooks.stepped.append(look)
    kernel.run()
    return seen, app


def test_scenario1_sends_no_80211p_frame(scenario_cache):
    seen, app = _flows(_config(30, comm=CommConfig(scenario="scenario1")), scenario_cache)
    medium = app.channel.technology("80211p").medium
    assert app.channel.sent["80211p"] == 0 and medium.records.frames_on_air == 0
    assert app.channel.sent["lte_push"] > 0
    assert seen and {path for _, _, path in seen} == {Route.CELLULAR}


def test_scenario2_uses_only_80211p(scenario_cache):
    seen, app = _flows(_config(30, comm=CommConfig(scenario="scenario2")), scenario_cache)
    assert app.channel.sent["lte_push"] == 0 and app.channel.sent["80211p"] > 0
    assert seen and {path for _, _, path in seen} == {Route.DIRECT_80211P}
    # every decoded (frame, receiver) pair reaches the receiver's knowledge, but for receivers or senders
    # that left the road between the reception and the next update
    decoded = app.channel.technology("80211p").medium.records.outcome_counts()["DECODED"]
    handed = app.metrics()["latency_by_path"]["direct_80211p"]["count"]
    assert 0.9 * decoded <= handed <= decoded


def test_scenario3_80211p_only_vehicles_hear_cellular_only_ones_through_a_relay(scenario_cache):
    seen, app = _flows(_config(40, seed=3, comm=CommConfig(scenario="scenario3")), scenario_cache)
    a_from_c = {path: n for (r, s, path), n in seen.items() if r == Obu.DSRC and s == Obu.CELLULAR}
    c_from_a = {path: n for (r, s, path), n in seen.items() if r == Obu.CELLULAR and s == Obu.DSRC}
    assert a_from_c and set(a_from_c) == {Route.RELAYED}  # C -> BS -> relay -> BS -> B -> A
    assert c_from_a and set(c_from_a) == {Route.RELAYED}  # and back, through B's pushes
    assert app.channel.sent["relayed_to_80211p"] > 0 and app.channel.sent["relayed_to_lte"] > 0
    b_direct = {path for (r, s, path) in seen if r == Obu.DUAL and s == Obu.DSRC}
    assert Route.DIRECT_80211P in b_direct


def test_without_relaying_the_two_technologies_never_meet(scenario_cache):
    seen, app = _flows(_config(30, seed=3, comm=CommConfig(scenario="scenario3", relay=False)), scenario_cache)
    assert not any(r == Obu.DSRC and s == Obu.CELLULAR for r, s, _ in seen)
    assert not any(r == Obu.CELLULAR and s == Obu.DSRC for r, s, _ in seen)
    assert app.channel.sent["relayed_to_80211p"] == 0


@given(seed=st.integers(0, 2**16), scenario=st.sampled_from(["scenario3", "mixed", "scenario1"]))
@settings(max_examples=4, deadline=None)
def test_no_information_reaches_a_vehicle_before_its_delivery(scenario_cache, seed, scenario):
    config = _config(15, seed=seed, comm=CommConfig(scenario=scenario))
    kernel = make_kernel(config, cache_dir=scenario_cache)
    app = make_application(config, kernel)
    original = app.channel.drain
    checked = []

    def drain():
        deliveries = original()
        for d in deliveries:
            sent = d.messages.rows["timestamp_ns"][d.row]
            assert np.all(d.arrival_ns <= kernel.now_ns)  # handed over only once arrived
            latency = d.arrival_ns - sent
            direct = d.path == Route.DIRECT_80211P
            assert np.all(latency[direct] >= 40_000)  # at least preamble + SIGNAL on air
            assert np.all(latency[~direct] >= 5_000_000)  # at least n+4 TTIs after the SR/grant
            checked.append(latency.size)
        return deliveries

    app.channel.drain = drain
    kernel.hooks.stepped.append(
        lambda kin: np.all(app.knowledge.arrival_ns <= kin.time_ns) or pytest.fail("knowledge from the future"))
    kernel.run()
    assert sum(checked) > 0


@pytest.mark.parametrize(("mode", "scenario", "fedavg"), [
    ("none", None, None), ("oracle", None, None), ("oracle", None, "qtable"),
    *[(m, s, None) for m in ("v2n", "v2x") for s in ("scenario1", "scenario2", "scenario3", "scenario4", "mixed")],
    ("v2x", "mixed", "qtable"), ("v2x", "mixed", "none"),
])
def test_every_mode_and_scenario_runs_60_s(scenario_cache, mode, scenario, fedavg):
    comm, app = mode_preset(mode)
    if scenario:
        comm = replace(comm, scenario=scenario)
    if fedavg:
        app = replace(app, fedavg=fedavg)
    result = run(RunConfig(kernel=KernelConfig(sim_time_s=60), seed=11, comm=comm, app=app), cache_dir=scenario_cache)
    # An untrained fleet behind the layer departs 17-34 vehicles in these 60 s depending on the random stream
    # (v2x mixed qtable, seeds 11-13, measured at c5b6c66): a fleet that moves departs well over a dozen.
    assert result.sim_time_s == 60 and result.departed > 15
    m = result.metrics
    assert m["learners"] == result.departed and m["q_updates"] > 0
    if comm.kind == "none":
        assert m["merge_gap_known_share"] == 0.0
    else:
        assert m["merge_gap_known_share"] > 0.3
    record = result.to_record()
    json.dumps(record)  # the record is JSON-serialisable
    assert record["platform"] == machine()  # and names the machine it ran on


def test_same_seed_same_run_different_seed_differs(scenario_cache):
    def record(seed: int) -> str:
        r = run(_config(30, seed=seed), cache_dir=scenario_cache).to_record()
        r.pop("wall_s"), r.pop("real_time_factor")
        return json.dumps(r, sort_keys=True)

    assert record(5) == record(5)
    assert record(5) != record(6)


def test_penetration_leaves_the_rest_to_sumo(scenario_cache):
    result = run(_config(60, seed=2, app=replace(mode_preset("v2x")[1], penetration=0.5)), cache_dir=scenario_cache)
    m = result.metrics
    assert m["learners"] + m["human_driven"] == result.departed
    assert 0.3 < m["learners"] / result.departed < 0.7
