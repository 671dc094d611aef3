"""The kernel against real SUMO: rates, clock, determinism, lifecycle hooks and collisions."""

from __future__ import annotations

import hashlib
import json
import math

import libsumo
import numpy as np
import pytest

from cosim.appconfig import AppConfig, CommConfig
from cosim.kernel import KernelConfig
from cosim.kinematics import Kinematics
from cosim.runconfig import RunConfig
from cosim.simulation import assemble, make_kernel, run
from cosim.sumo_bridge import UNCHECKED_SPEED_MODE, SumoBridge, SumoError
from radios.config import ConfigError
from radios.units import NS_PER_S, s_to_ns
from scenarios.merge import MergeConfig


def _config(sim_time_s: float = 60.0, seed: int = 0, **traffic) -> RunConfig:
    return RunConfig(traffic=MergeConfig(**traffic), kernel=KernelConfig(sim_time_s=sim_time_s), seed=seed)


def _trace_digest(kernel) -> list[str]:
    """A digest of every step's kinematics, for bit-for-bit comparisons."""
    digests: list[str] = []

    def record(kin: Kinematics) -> None:
        h = hashlib.sha256(repr(kin.ids).encode())
        for arr in (kin.x_m, kin.y_m, kin.speed_m_s, kin.accel_m_s2, kin.leader_gap_m):
            h.update(arr.tobytes())
        digests.append(h.hexdigest())

    kernel.hooks.stepped.append(record)
    return digests


def test_demand_follows_the_configured_rates(scenario_cache):
    """Loaded (generated) vehicles per flow match the Poisson rates within 4 sigma, summed over seeds."""
    sim_time_s, seeds = 60.0, range(4)
    counts = {"highway": 0, "ramp": 0}
    departed = 0
    for seed in seeds:
        kernel = make_kernel(_config(sim_time_s, seed, flow_rate_veh_h=1400), cache_dir=scenario_cache)
        kernel.run()
        for vid in kernel.loaded:
            counts[vid.split(".")[0]] += 1
        departed += len(kernel.departed)
        assert set(kernel.departed) <= set(kernel.loaded)
    for flow, rate_veh_h in (("highway", 2250.0), ("ramp", 1400.0)):
        expected = rate_veh_h / 3600.0 * sim_time_s * len(seeds)
        assert abs(counts[flow] - expected) <= 4 * math.sqrt(expected), (flow, counts[flow], expected)
    assert departed >= 0.7 * sum(counts.values())  # insertion may lag in congestion, not by much


def test_kernel_clock_equals_sumo_time_at_every_step(scenario_cache):
    kernel = make_kernel(_config(20.0), cache_dir=scenario_cache)
    pairs: list[tuple[int, int, int]] = []
    kernel.hooks.stepped.append(
        lambda kin: pairs.append((kernel.now_ns, kin.time_ns, s_to_ns(libsumo.simulation.getTime()))))
    kernel.run()
    assert len(pairs) == 200
    assert all(isinstance(now, int) for now, _, _ in pairs)
    assert all(now == t == sumo for now, t, sumo in pairs)
    assert [now for now, _, _ in pairs] == [k * NS_PER_S // 10 for k in range(1, 201)]


def test_kinematics_are_consistent(scenario_cache):
    kernel = make_kernel(_config(40.0), cache_dir=scenario_cache)
    seen: list[Kinematics] = []
    kernel.hooks.stepped.append(seen.append)
    kernel.run()
    kin = seen[-1]
    assert len(kin) > 5
    assert kin.xy_m.shape == (len(kin), 2)
    assert np.all(kin.speed_m_s >= 0) and np.all(kin.speed_m_s <= 20.0 + 1e-9)
    assert set(kin.edge) <= {"highway_left", "highway_right", "ramp", ":merge_0", ":merge_1"}
    for i, lead in enumerate(kin.leader):
        if lead:
            j = kin.row[lead]
            assert kin.leader_gap_m[i] >= 0
            assert math.dist(kin.xy_m[i], kin.xy_m[j]) == pytest.approx(kin.leader_gap_m[i] + 5.0, abs=5.0)
        else:
            assert kin.leader_gap_m[i] == math.inf


def test_same_seed_same_run_different_seed_differs(scenario_cache):
    traces = []
    for seed in (7, 7, 8):
        kernel = make_kernel(_config(30.0, seed), cache_dir=scenario_cache)
        digest = _trace_digest(kernel)
        kernel.run()
        traces.append((tuple(kernel.loaded), tuple(kernel.departed), tuple(digest)))
    assert traces[0] == traces[1]
    assert traces[0] != traces[2]


def test_a_kernel_advanced_in_pieces_runs_exactly_as_run(scenario_cache):
    """start / advance / close, in uneven pieces (between steps and on them), give run()'s trace bit for bit."""
    whole = make_kernel(_config(20.0, seed=3), cache_dir=scenario_cache)
    expected = _trace_digest(whole)
    whole.run()
    stepped = make_kernel(_config(20.0, seed=3), cache_dir=scenario_cache)
    digest = _trace_digest(stepped)
    clocks = []
    stepped.start()
    try:
        for until_ns in (0, 50_000_000, 100_000_000, 1_234_567_891, s_to_ns(7.0), s_to_ns(19.95), s_to_ns(60.0)):
            stepped.advance(until_ns)
            clocks.append(stepped.now_ns)
            assert stepped.now_ns <= until_ns
    finally:
        stepped.close()
    assert digest == expected and len(digest) == 200
    assert clocks[:3] == [0, 0, 100_000_000]  # the step due at 0.1 s is processed by advance(0.1 s)
    assert clocks[-1] == s_to_ns(20.0) and stepped.finished


def test_a_second_simulation_in_one_process_fails_clearly(scenario_cache):
    first = make_kernel(_config(5.0), cache_dir=scenario_cache)
    second = make_kernel(_config(5.0), cache_dir=scenario_cache)
    with pytest.raises(RuntimeError, match="before start"):
        first.advance(s_to_ns(1.0))
    first.start()
    try:
        with pytest.raises(SumoError, match="libsumo runs one simulation per process"):
            second.start()
    finally:
        first.close()
    second.run()  # once the first is closed, another can run
    assert second.finished


def test_a_deferred_decision_changes_nothing_in_the_run(scenario_cache):
    """A controller that defers every step's decision (as an RL env asks its caller) gets the same record."""
    config = RunConfig(kernel=KernelConfig(sim_time_s=5.0), seed=3, app=AppConfig(), comm=CommConfig())
    simulation = assemble(config, cache_dir=scenario_cache)
    kernel, app = simulation.kernel, simulation.app
    asked: set[int] = set()

    class Deferring:
        speed_mode = app.speed_mode
        adopt = staticmethod(app.adopt)

        def accelerations(self, kin):
            if kin.time_ns not in asked:
                asked.add(kin.time_ns)
                return None
            return app.accelerations(kin)

    kernel.controller = Deferring()
    kernel.start()
    deferrals = 0
    while not kernel.finished or kernel.deciding:
        kernel.advance(kernel.end_ns)
        deferrals += kernel.deciding
    kernel.close()
    assert deferrals > 10 and app.totals.updates > 0

    def comparable(record):  # as JSON, where NaN equals NaN (an empty latency summary)
        return json.dumps({k: v for k, v in record.items() if k not in ("wall_s", "real_time_factor")},
                          sort_keys=True, default=str)

    assert comparable(simulation.result(0.0).to_record()) == comparable(run(config, cache_dir=scenario_cache)
                                                                         .to_record())


def test_lifecycle_hooks_see_every_vehicle_once(scenario_cache):
    kernel = make_kernel(_config(120.0), cache_dir=scenario_cache)
    departed, arrived, alive = [], [], set()

    def on_departed(ids, kin):
        assert set(ids) <= set(kin.ids)
        departed.extend(ids)
        alive.update(ids)

    def on_arrived(ids, time_ns):
        assert time_ns == kernel.now_ns
        arrived.extend(ids)
        alive.difference_update(ids)

    kernel.hooks.departed.append(on_departed)
    kernel.hooks.arrived.append(on_arrived)
    kernel.hooks.stepped.append(lambda kin: alive == set(kin.ids) or pytest.fail("alive set mismatch"))
    kernel.run()
    assert len(departed) == len(set(departed)) == len(kernel.departed)
    assert len(arrived) == len(set(arrived)) > 0
    assert set(arrived) <= set(departed)


class Ram:
    """Drives every vehicle: the leaderless one keeps its speed, every follower accelerates into its leader."""

    speed_mode = UNCHECKED_SPEED_MODE

    def adopt(self, ids):
        return list(ids)

    def accelerations(self, kin):
        return np.arange(len(kin)), np.where(np.isinf(kin.leader_gap_m), 0.0, 1.5)


def test_a_follower_driven_into_its_leader_collides_once(scenario_cache):
    kernel = make_kernel(_config(60.0), Ram(), cache_dir=scenario_cache)
    before: dict[str, str] = {}
    hooked = []
    kernel.hooks.stepped.append(lambda kin: before.update(zip(kin.ids, kin.leader, strict=True)))
    kernel.hooks.collided.append(hooked.extend)
    gone_after: list[tuple[set[str], set[str]]] = []
    kernel.hooks.collided.append(lambda events: gone_after.append(
        ({v for e in events for v in (e.collider, e.victim)}, set(libsumo.vehicle.getIDList()))))
    kernel.run()
    assert len(kernel.collisions) > 0
    assert hooked == kernel.collisions
    pairs = [frozenset((c.collider, c.victim)) for c in kernel.collisions]
    assert len(pairs) == len(set(pairs))
    for c in kernel.collisions:
        assert before[c.collider] == c.victim  # the follower ran into the vehicle it followed
        assert math.isfinite(c.x_m) and math.isfinite(c.y_m)
    for crashed, present in gone_after:
        assert not crashed & present  # removed from the road (--collision.action remove)
    assert not {v for c in kernel.collisions for v in (c.collider, c.victim)} & set(kernel.arrived)


def test_sumo_driven_default_is_safe(scenario_cache):
    result = run(_config(60.0), cache_dir=scenario_cache)
    assert result.accidents == 0 and result.departed > 30


def test_sumo_start_failure_names_sumo_reason(tmp_path, scenario_cache):
    bridge = SumoBridge(tmp_path / "missing.net.xml", tmp_path / "missing.rou.xml", step_ns=100_000_000, seed=1,
                        min_gap_m=2.5, leader_lookahead_m=100.0)
    with pytest.raises(SumoError, match=r"SUMO refused to start: .*missing\.net\.xml.*not accessible"):
        bridge.start()
    assert run(_config(1.0), cache_dir=scenario_cache).sim_time_s == 1.0  # a later simulation can still start


@pytest.mark.parametrize(("field", "value"), [("step_s", 0.0), ("sim_time_s", -1.0), ("step_s", "0.1")])
def test_kernel_config_rejects_bad_values(field, value):
    with pytest.raises(ConfigError, match=field):
        KernelConfig(**{field: value})
