"""The safety layer: Krauss's safe speed, the virtual leaders of the merge, and scripted vehicles on real SUMO."""

from __future__ import annotations

from dataclasses import replace

import libsumo
import numpy as np
import pytest

from cosim.appconfig import mode_preset
from cosim.awareness import RoadCode
from cosim.kernel import KernelConfig
from cosim.kinematics import Kinematics
from cosim.knowledge import FIELDS, Knowledge, Route
from cosim.learning_config import QLearningConfig
from cosim.merge_gap import MergeGeometry, geometry_from_net
from cosim.qtable_file import save_q_table
from cosim.runconfig import RunConfig
from cosim.safety import SafetyConfig, SafetyLayer, krauss_safe_speed
from cosim.simulation import make_application, make_kernel, run
from cosim.state import StateSpace
from cosim.sumo_bridge import SAFE_SPEED_MODE, UNCHECKED_SPEED_MODE
from experiments.layer_probe import policy_table
from radios.config import ConfigError
from scenarios.merge import MergeConfig, build_merge

STEP_S = 0.1


#: (emergency deceleration, gap, speed) where physics allows stopping in the gap: v^2 / 2b + v dt <= gap.
STOPPABLE = [(b, g, v) for b in (2.0, 4.5, 8.0) for g, v in ((20.0, 20.0), (60.0, 20.0), (5.0, 5.0), (100.0, 30.0))
             if v**2 / (2 * b) + v * STEP_S <= g]


@pytest.mark.parametrize(("decel", "gap_m", "speed_m_s"), STOPPABLE)
def test_following_the_krauss_speed_stops_behind_a_stopped_leader(decel, gap_m, speed_m_s):
    """Euler steps (SUMO's default update) at the capped speed never cross a standing leader, whenever
    the follower could stop in the gap at `decel`."""
    gap, v = gap_m, speed_m_s
    for _ in range(2000):
        safe = float(krauss_safe_speed(np.array(gap), np.array(0.0), np.array(v), STEP_S, decel))
        v = max(min(v, safe), max(v - decel * STEP_S, 0.0))
        gap -= v * STEP_S
        assert gap >= 0.0
    assert v < 1e-3 and gap < 1.0  # it closes in, not stops far away


def test_krauss_speed_is_the_leader_speed_at_the_equilibrium_gap():
    """Krauss's equilibrium: at gap v_l * tau the safe speed equals the leader's; more gap, more speed."""
    v = np.array([10.0, 20.0])
    assert krauss_safe_speed(v * STEP_S, v, v, STEP_S, 4.5) == pytest.approx(v)
    assert (krauss_safe_speed(v * STEP_S + 5.0, v, v, STEP_S, 4.5) > v).all()
    assert krauss_safe_speed(np.array([-3.0]), np.array([0.0]), np.array([5.0]), STEP_S, 4.5)[0] == 0.0


def _layer(rule: str = "priority", yield_at: str = "at_once", geometry: MergeGeometry | None = None) -> SafetyLayer:
    return SafetyLayer(SafetyConfig(merge_rule=rule, yield_at=yield_at), geometry or MergeGeometry(0.0, 0.0),
                       step_s=STEP_S, vehicle_length_m=5.0, min_gap_m=2.5, max_speed_m_s=20.0,
                       freshness_ns=1_000_000_000)


def _knowledge(receiver: int, sender: int, x_m: float, speed_m_s: float, road: RoadCode, ts_ns: int) -> Knowledge:
    k = Knowledge(4)
    values = np.zeros((len(FIELDS), 1))
    values[FIELDS.index("x_m")], values[FIELDS.index("speed_m_s")] = x_m, speed_m_s
    k.store(np.array([receiver]), np.array([sender]), np.array([ts_ns]), np.array([ts_ns]), np.array([road]),
            np.array([Route.ORACLE]), values)
    return k


def test_a_ramp_vehicle_yields_to_a_known_highway_vehicle_due_first():
    """Ego on the ramp 100 m out at 15 m/s (6.7 s); a highway vehicle 60 m out at 10 m/s (6 s), heard 0.2 s
    ago: the ego follows it virtually, its gap the distance from the foe's rear (extrapolated) to the ego."""
    layer = _layer()
    k = _knowledge(0, 1, -60.0, 10.0, RoadCode.HIGHWAY_BEFORE_MERGE, 0)
    gap, speed = layer.virtual_leaders(k, np.array([0]), np.array([RoadCode.RAMP]), np.array([100.0]),
                                       np.array([15.0]), 200_000_000)
    assert gap[0, 1] == pytest.approx(100.0 - (60.0 - 10.0 * 0.2) - 5.0)
    assert speed[0, 1] == 10.0 and np.isinf(np.delete(gap[0], 1)).all()


#: The ramp's stop line 6 m before the merge point (the highway's 5 m).
STOP_LINES = MergeGeometry(0.0, 0.0, stop_lines=((RoadCode.RAMP, 6.0), (RoadCode.HIGHWAY_BEFORE_MERGE, 5.0)))


def test_a_foe_due_first_but_behind_stops_the_ego_at_once_or_at_its_stop_line():
    """Ego on the ramp 100 m out at 15 m/s (6.7 s); a highway vehicle 150 m out at 30 m/s (5 s): due first,
    yet its mapped rear is 55 m behind the ego. `at_once` follows it at that negative gap; `stop_line` makes
    the ego wait for it at the ramp's stop line, a standing obstacle 94 m ahead."""
    k = _knowledge(0, 1, -150.0, 30.0, RoadCode.HIGHWAY_BEFORE_MERGE, 0)
    ego = (np.array([0]), np.array([RoadCode.RAMP]), np.array([100.0]), np.array([15.0]), 0)
    gap, speed = _layer(geometry=STOP_LINES).virtual_leaders(k, *ego)
    assert (gap[0, 1], speed[0, 1]) == (pytest.approx(100.0 - 150.0 - 5.0), 30.0)
    gap, speed = _layer(yield_at="stop_line", geometry=STOP_LINES).virtual_leaders(k, *ego)
    assert (gap[0, 1], speed[0, 1]) == (pytest.approx(100.0 - 6.0), 0.0)
    assert np.isinf(np.delete(gap[0], 1)).all()


def test_stop_line_follows_a_foe_ahead_as_before():
    """A foe due first and ahead of the ego on its mapped approach is its virtual leader under either rule."""
    k = _knowledge(0, 1, -60.0, 10.0, RoadCode.HIGHWAY_BEFORE_MERGE, 0)
    ego = (np.array([0]), np.array([RoadCode.RAMP]), np.array([100.0]), np.array([15.0]), 200_000_000)
    before = _layer(geometry=STOP_LINES).virtual_leaders(k, *ego)
    after = _layer(yield_at="stop_line", geometry=STOP_LINES).virtual_leaders(k, *ego)
    assert np.array_equal(before[0], after[0]) and np.array_equal(before[1], after[1])
    assert np.isfinite(after[0][0, 1]) and after[1][0, 1] == 10.0


def test_a_highway_vehicle_follows_only_a_committed_ramp_vehicle():
    layer = _layer()
    far = _knowledge(0, 1, -50.0, 10.0, RoadCode.RAMP, 0)  # 50 m out: not committed, the highway goes first
    near = _knowledge(0, 1, -20.0, 10.0, RoadCode.RAMP, 0)  # 20 m out and nearer than the ego: committed
    ego = (np.array([0]), np.array([RoadCode.HIGHWAY_BEFORE_MERGE]), np.array([40.0]), np.array([15.0]), 0)
    assert np.isinf(layer.virtual_leaders(far, *ego)[0]).all()
    assert layer.virtual_leaders(near, *ego)[0][0, 1] == pytest.approx(40.0 - 20.0 - 5.0)
    # ...and that committed ramp vehicle does not yield to the ego in turn (one rule for both sides)
    back = _knowledge(1, 0, -40.0, 15.0, RoadCode.HIGHWAY_BEFORE_MERGE, 0)
    assert np.isinf(layer.virtual_leaders(back, np.array([1]), np.array([RoadCode.RAMP]), np.array([20.0]),
                                          np.array([10.0]), 0)[0]).all()


def test_stale_or_same_road_knowledge_gives_no_virtual_leader():
    layer = _layer("first_come")
    ego = (np.array([0]), np.array([RoadCode.RAMP]), np.array([100.0]), np.array([5.0]))
    stale = _knowledge(0, 1, -30.0, 10.0, RoadCode.HIGHWAY_BEFORE_MERGE, 0)
    assert np.isfinite(layer.virtual_leaders(stale, *ego, 900_000_000)[0]).any()
    assert np.isinf(layer.virtual_leaders(stale, *ego, 1_100_000_000)[0]).all()  # older than freshness
    same_road = _knowledge(0, 1, -30.0, 10.0, RoadCode.RAMP, 0)
    assert np.isinf(layer.virtual_leaders(same_road, *ego, 0)[0]).all()


def test_the_cap_bounds_braking_and_top_speed_and_counts_overrides():
    layer = _layer()
    wanted = np.array([25.0, 10.15, 9.85])
    speed = np.array([10.0, 10.0, 10.0])
    gaps = np.array([np.inf, 3.0, np.inf])  # the second is about to hit a standing leader
    capped = layer.cap(wanted, speed, gaps, np.zeros(3), np.full((3, 0), np.inf), np.zeros((3, 0)))
    assert capped[0] == 20.0  # the vehicles' top speed (Table II)
    assert capped[1] == pytest.approx(10.0 - 4.5 * STEP_S)  # braking bounded by the emergency deceleration
    assert capped[2] == 9.85  # a safe command passes untouched
    assert (layer.totals.commands, layer.totals.overrides) == (3, 2)


@pytest.mark.parametrize(("field", "value"), [("mode", "strict"), ("emergency_decel_m_s2", 0.0),
                                              ("emergency_decel_m_s2", float("nan")), ("sensor_range_m", -1.0),
                                              ("merge_rule", "zipper"), ("junction", "area"),
                                              ("yield_at", "later"), ("precedence", "ramp")])
def test_safety_config_rejects_bad_values(field, value):
    with pytest.raises(ConfigError, match="safety" if field == "mode" else field):
        SafetyConfig(**{field: value})


@pytest.mark.parametrize("precedence", ["rule", "radar"])
@pytest.mark.parametrize("yield_at", ["at_once", "stop_line"])
@pytest.mark.parametrize("junction", ["point", "lanes"])
@pytest.mark.parametrize("mode", ["informed", "sumo", "off"])
def test_a_layer_s_label_names_it_and_reads_back(mode, junction, yield_at, precedence):
    layer = SafetyConfig(mode=mode, junction=junction, yield_at=yield_at, precedence=precedence)
    assert SafetyConfig.from_label(layer.label) == layer
    assert layer.label.startswith(mode) and ("stopline" in layer.label) == (yield_at == "stop_line")
    assert layer.label.endswith("-radar") == (precedence == "radar")
    assert SafetyConfig(yield_at="stop_line", junction="lanes").label == "informed-stopline-lanes"
    assert SafetyConfig().label == "informed"


@pytest.mark.parametrize("label", ["informed-lanes-stopline", "informed-radar-lanes", "informed-fast", "fast",
                                   "informed-", ""])
def test_a_label_that_names_no_layer_is_refused(label):
    with pytest.raises(ConfigError, match="safety"):
        SafetyConfig.from_label(label)


LANES = ((":merge_0", RoadCode.RAMP), (":merge_1", RoadCode.HIGHWAY_BEFORE_MERGE))


def _one_learner(edge: str, x_m: float, speed_m_s: float) -> Kinematics:
    """One learner on `edge` at x_m (the merge point at x 600 m), no radar leader."""
    return Kinematics(time_ns=0, ids=("ego",), x_m=np.array([x_m]), y_m=np.array([0.0]),
                      speed_m_s=np.array([speed_m_s]), accel_m_s2=np.zeros(1), heading_deg=np.zeros(1),
                      lane=(f"{edge}_0",), edge=(edge,), leader=("",), leader_gap_m=np.array([np.inf]))


@pytest.mark.parametrize(("junction_lanes", "x_m", "other_x_m", "capped"),
                         [((), 598.0, 599.0, False), (LANES, 598.0, 599.0, True), (LANES, 601.0, 602.0, False)])
def test_lanes_keep_a_vehicle_on_the_junction_on_its_approach_until_the_merge_point(junction_lanes, x_m,
                                                                                    other_x_m, capped):
    """On the ramp's internal lane at 5 m/s, 1 m behind a known highway vehicle: 2 m before the merge point,
    under `point` the ego is past the merge already and nothing caps it, under `lanes` it yields (the other's
    rear must clear the point first); past the point it yields no more (the other counts still, 2 m past)."""
    layer = SafetyLayer(SafetyConfig(), MergeGeometry(600.0, 0.0, junction_lanes), step_s=STEP_S,
                        vehicle_length_m=5.0, min_gap_m=2.5, max_speed_m_s=20.0, freshness_ns=1_000_000_000)
    known = _knowledge(0, 1, other_x_m, 5.0, RoadCode.HIGHWAY_BEFORE_MERGE, 0)
    commanded = layer.commanded_speeds(_one_learner(":merge_0", x_m, 5.0), np.array([0]), np.array([0]),
                                       np.array([5.5]), known)
    assert commanded[0] == (pytest.approx(5.0 - 4.5 * STEP_S) if capped else 5.5)


@pytest.mark.parametrize(("precedence", "foe_radar_gap_m", "capped"),
                         [("rule", 3.0, True), ("radar", 3.0, False), ("radar", 151.0, True)])
def test_radar_precedence_follows_no_foe_whose_radar_leader_is_the_ego(precedence, foe_radar_gap_m, capped):
    """The same junction as above, the known highway vehicle now a learner whose radar leader is the ego: under
    `radar` the ego does not yield to it, unless the ego is beyond that vehicle's sensor range (150 m)."""
    layer = SafetyLayer(SafetyConfig(junction="lanes", precedence=precedence), MergeGeometry(600.0, 0.0, LANES),
                        step_s=STEP_S, vehicle_length_m=5.0, min_gap_m=2.5, max_speed_m_s=20.0,
                        freshness_ns=1_000_000_000)
    kin = Kinematics(time_ns=0, ids=("ego", "foe"), x_m=np.array([598.0, 599.0]), y_m=np.zeros(2),
                     speed_m_s=np.full(2, 5.0), accel_m_s2=np.zeros(2), heading_deg=np.zeros(2),
                     lane=(":merge_0_0", ":merge_1_0"), edge=(":merge_0", ":merge_1"), leader=("", "ego"),
                     leader_gap_m=np.array([np.inf, foe_radar_gap_m]))
    known = _knowledge(0, 1, 599.0, 5.0, RoadCode.HIGHWAY_BEFORE_MERGE, 0)
    commanded = layer.commanded_speeds(kin, np.array([0, 1]), np.array([0, 1]), np.array([5.5, 5.5]), known)
    assert commanded[0] == (pytest.approx(5.0 - 4.5 * STEP_S) if capped else 5.5)


def test_lanes_read_each_internal_edge_s_approach_from_the_net(scenario_cache):
    net = build_merge(MergeConfig(), scenario_cache).net_file
    edges = [":merge_0", ":merge_1", "ramp", "highway_left", "highway_right"]
    after = RoadCode.AFTER_MERGE
    assert geometry_from_net(net).roads(edges).tolist() == [after, after, RoadCode.RAMP,
                                                            RoadCode.HIGHWAY_BEFORE_MERGE, after]
    # each approach's stop line is where its lane ends: a vehicle there is that far from the merge point
    point = geometry_from_net(net)
    for edge, road in (("ramp", RoadCode.RAMP), ("highway_left", RoadCode.HIGHWAY_BEFORE_MERGE)):
        end = _lane_end(net, edge)
        line = point.stop_line_m(np.array([road]))[0]
        assert line == pytest.approx(float(point.distance_to_merge_m(np.array([end[0]]), np.array([end[1]]))[0]))
        assert 2.0 < line < 10.0  # the junction's edge, a few metres before its centre
    lanes = geometry_from_net(net, internal_as_approach=True)
    assert sorted(lanes.internal_approaches) == sorted(LANES)
    assert lanes.roads(edges).tolist() == [RoadCode.RAMP, RoadCode.HIGHWAY_BEFORE_MERGE, RoadCode.RAMP,
                                           RoadCode.HIGHWAY_BEFORE_MERGE, after]
    past = lanes.distance_to_merge_m(np.array([lanes.merge_x_m - 3.0, lanes.merge_x_m + 3.0]),
                                     np.full(2, lanes.merge_y_m))
    assert past.tolist() == [3.0, -3.0]  # negative past the merge point


def _lane_end(net, edge: str) -> tuple[float, float]:
    """The last point of lane 0 of `edge`, as SUMO itself reports it."""
    libsumo.start(["sumo", "--net-file", str(net), "--no-step-log", "true"])
    try:
        return libsumo.lane.getShape(f"{edge}_0")[-1]
    finally:
        libsumo.close()


# --- scripted vehicles on the Table II merge -------------------------------------------------------


def _keep_speed_prior(tmp_path) -> str:
    """A frozen Q-table whose best action is 'keep speed' in every state: the learners drive as scripted."""
    n = StateSpace().n_states
    q = np.zeros((n, 3))
    q[:, 1] = 1.0
    path = tmp_path / "keep.npz"
    save_q_table(path, q, np.ones((n, 3), dtype=np.int64))
    return str(path)


def _scripted(tmp_path, cache, mode: str, safety: str | SafetyConfig, vehicles: dict[str, tuple[str, float, float]],
              sim_time_s: float = 45.0, yield_at: str = "at_once", policy: str = "keep", lanes: dict | None = None):
    """Run the empty merge with the given vehicles (id -> route, metres to the merge point, speed) inserted at
    0.1 s, learners keeping their speed (or `policy`'s, `experiments.layer_probe`); return (kernel, app, each
    vehicle's speeds step by step), and each vehicle's last lane in `lanes`."""
    comm, app = mode_preset(mode)
    table = (_keep_speed_prior(tmp_path) if policy == "keep"
             else policy_table(tmp_path / f"{policy}.npz", policy, app.states, app.t_min_s))
    layer = safety if isinstance(safety, SafetyConfig) else SafetyConfig(mode=safety, yield_at=yield_at)
    app = replace(app, qlearning=QLearningConfig(frozen=True, prior_path=table), safety=layer)
    traffic = MergeConfig(flow_rate_veh_h=0, highway_flow_veh_h=0)
    cfg = RunConfig(traffic=traffic, kernel=KernelConfig(sim_time_s=sim_time_s), app=app, comm=comm)
    kernel = make_kernel(cfg, cache_dir=cache)
    application = make_application(cfg, kernel)
    length = {"highway": traffic.highway_left_m, "ramp": traffic.ramp_m}
    speeds: dict[str, list[float]] = {v: [] for v in vehicles}

    def step(kin) -> None:
        if kin.time_ns == 100_000_000:
            for vid, (route, to_merge_m, speed) in vehicles.items():
                libsumo.vehicle.add(vid, route, typeID="car", depart="now", departPos=str(length[route] - to_merge_m),
                                    departSpeed=str(speed))
        for vid, seen in speeds.items():
            if vid in kin.row:
                seen.append(float(kin.speed_m_s[kin.row[vid]]))
                if lanes is not None:
                    lanes[vid] = kin.lane[kin.row[vid]]

    kernel.hooks.stepped.append(step)
    kernel.run()
    return kernel, application, speeds


#: The highway vehicle reaches the merge point at 10.0 s (100 m at 10 m/s), the faster ramp one 0.5 s later.
MERGING_PAIR = {"h": ("highway", 100.0, 10.0), "r": ("ramp", 157.5, 15.0)}


@pytest.mark.parametrize("yield_at", ["at_once", "stop_line"])
def test_informed_vehicles_that_know_each_other_do_not_collide_and_the_later_yields(tmp_path, scenario_cache,
                                                                                  yield_at):
    kernel, app, speeds = _scripted(tmp_path, scenario_cache, "oracle", "informed", MERGING_PAIR, yield_at=yield_at)
    assert kernel.collisions == []
    assert set(kernel.arrived) == {"h", "r"}
    assert min(speeds["r"]) < 10.5  # the ramp vehicle slowed to the highway vehicle's speed to fall in behind it
    assert min(speeds["h"]) == pytest.approx(10.0)  # the highway vehicle kept its speed
    assert app.metrics()["safety_overrides"] > 0


#: The highway vehicle, 400 m out at 20 m/s, is due at the merge point at 20 s; the ramp one, 250 m out at
#: 10 m/s, at 25 s: the highway one is due first but starts 150 m behind it on the mapped approach.
FAST_FROM_BEHIND = {"h": ("highway", 400.0, 20.0), "r": ("ramp", 250.0, 10.0)}


@pytest.mark.parametrize("yield_at", ["at_once", "stop_line"])
def test_a_ramp_vehicle_waits_for_a_foe_due_first_where_its_rule_says(tmp_path, scenario_cache, yield_at):
    """`at_once` brakes the ramp vehicle to a stop 250 m before the merge (and a learner that keeps its
    speed stays there); `stop_line` lets it drive on (the highway one overtakes it on the mapped approach,
    then leads it virtually) and both arrive. No collision either way, the highway vehicle undisturbed."""
    kernel, _, speeds = _scripted(tmp_path, scenario_cache, "oracle", "informed", FAST_FROM_BEHIND, sim_time_s=60.0,
                                  yield_at=yield_at)
    assert kernel.collisions == [] and min(speeds["h"]) == pytest.approx(20.0)
    if yield_at == "at_once":
        assert min(speeds["r"]) == 0.0 and set(kernel.arrived) == {"h"}
    else:
        assert min(speeds["r"]) > 5.0 and set(kernel.arrived) == {"h", "r"}


def test_a_vehicle_that_waits_past_sumo_s_teleport_time_stays_where_it_stands(tmp_path, scenario_cache):
    """The ramp vehicle `at_once` stopped waits 320 s: SUMO does not teleport it (300 s by default), so its
    kinematics stay real (no -2^30 speed while off the road) and it is still there at the end."""
    kernel, _, speeds = _scripted(tmp_path, scenario_cache, "oracle", "informed", FAST_FROM_BEHIND,
                                  sim_time_s=320.0)
    assert set(kernel.arrived) == {"h"} and kernel.collisions == []
    assert len(speeds["r"]) == 3199 and min(speeds["r"]) == 0.0 and speeds["r"][-1] == 0.0


@pytest.mark.parametrize("yield_at", ["at_once", "stop_line"])
def test_behind_stop_line_the_ramp_merges_its_demand_and_behind_at_once_it_stays_blocked(tmp_path, scenario_cache,
                                                                                        yield_at):
    """The Table II traffic (1400 veh/h on the ramp, 2250 on the highway) for 60 s, oracle knowledge, every
    learner always wanting to accelerate, so that the layer alone sets the speeds: `at_once` lets at most
    2 ramp vehicles depart (the first is braked to a stop near the ramp's start and waits there), while
    `stop_line` merges nearly all of the ~23 the ramp's Poisson inflow loads; no accident either way."""
    comm, app = mode_preset("oracle")
    accelerating = policy_table(tmp_path / "accelerate.npz", "accelerate", app.states, app.t_min_s)
    app = replace(app, qlearning=QLearningConfig(frozen=True, prior_path=accelerating),
                  safety=SafetyConfig(yield_at=yield_at))
    cfg = RunConfig(kernel=KernelConfig(sim_time_s=60), seed=1, app=app, comm=comm)
    kernel = make_kernel(cfg, cache_dir=scenario_cache)
    make_application(cfg, kernel)
    kernel.run()
    loaded = sum(v.startswith("ramp") for v in kernel.loaded)
    departed = sum(v.startswith("ramp") for v in kernel.departed)
    assert kernel.collisions == [] and loaded >= 15
    assert departed <= 2 if yield_at == "at_once" else departed >= loaded - 3


#: The ramp vehicle, 10 m out at 4.5 m/s, enters the junction first, the highway one (5 m out at 1 m/s) right
#: behind it: SUMO's leader relation on the converging internal lanes makes the ramp vehicle the highway one's
#: radar leader, while the priority rule, by distance to the junction's centre, has the ramp vehicle yield.
ENTERING_TOGETHER = {"h": ("highway", 5.0, 1.0), "r": ("ramp", 10.0, 4.5)}


@pytest.mark.parametrize("precedence", ["rule", "radar"])
def test_under_radar_precedence_two_vehicles_entering_the_junction_together_both_leave(tmp_path, scenario_cache,
                                                                                      precedence):
    """Oracle knowledge, the study's layer (stop_line, lanes), learners that always want to accelerate: under
    `rule` the pair stands on the junction's two internal lanes, each waiting for the other, to the end; under
    `radar` the ramp vehicle goes on (the highway one follows it on its radar) and both arrive, no collision."""
    layer = SafetyConfig(yield_at="stop_line", junction="lanes", precedence=precedence)
    lanes: dict[str, str] = {}
    kernel, _, speeds = _scripted(tmp_path, scenario_cache, "oracle", layer, ENTERING_TOGETHER, sim_time_s=40.0,
                                  policy="accelerate", lanes=lanes)
    assert kernel.collisions == []
    if precedence == "rule":
        assert kernel.arrived == [] and speeds["h"][-1] == speeds["r"][-1] == 0.0
        assert sorted(lanes.values()) == sorted(f"{edge}_0" for edge, _ in LANES)
    else:
        assert set(kernel.arrived) == {"h", "r"}


def test_informed_vehicles_that_heard_nothing_collide(tmp_path, scenario_cache):
    kernel, _, _ = _scripted(tmp_path, scenario_cache, "none", "informed", MERGING_PAIR)
    assert len(kernel.collisions) == 1


def test_sumo_safe_speed_avoids_the_same_collision(tmp_path, scenario_cache):
    kernel, app, _ = _scripted(tmp_path, scenario_cache, "none", "sumo", MERGING_PAIR)
    assert kernel.collisions == [] and set(kernel.arrived) == {"h", "r"}
    assert app.speed_mode == SAFE_SPEED_MODE


@pytest.mark.parametrize("decel", [3.0, 4.5, 9.0])
def test_a_follower_closing_on_a_stopped_leader_never_collides(tmp_path, scenario_cache, decel):
    """A learner standing 150 m before the merge and another at 20 m/s 450 m behind it, both keeping their
    speed: once the standing one is within the radar's range the cap stops the follower behind it."""
    comm, app = mode_preset("none")
    app = replace(app, qlearning=QLearningConfig(frozen=True, prior_path=_keep_speed_prior(tmp_path)),
                  safety=SafetyConfig(emergency_decel_m_s2=decel))
    cfg = RunConfig(traffic=MergeConfig(flow_rate_veh_h=0, highway_flow_veh_h=0), kernel=KernelConfig(sim_time_s=40),
                    app=app, comm=comm)
    kernel = make_kernel(cfg, cache_dir=scenario_cache)
    make_application(cfg, kernel)
    closest: list[float] = []

    def step(kin) -> None:
        if kin.time_ns == 100_000_000:
            libsumo.vehicle.add("leader", "highway", typeID="car", depart="now", departPos="450", departSpeed="0")
            libsumo.vehicle.add("follower", "highway", typeID="car", depart="now", departPos="0",
                                departSpeed="20")
        if "follower" in kin.row:
            closest.append(float(kin.leader_gap_m[kin.row["follower"]]))

    kernel.hooks.stepped.append(step)
    kernel.run()
    assert kernel.collisions == []
    assert closest and 0.0 < min(closest) < 10.0  # it did close in (the cap is not a wall far away)


def test_off_keeps_the_unchecked_speed_mode_and_no_cap(tmp_path, scenario_cache):
    """`off`: speed mode 32 and the learner's command as it is (here: straight into the other vehicle)."""
    kernel, app, speeds = _scripted(tmp_path, scenario_cache, "oracle", "off", MERGING_PAIR)
    assert app.speed_mode == UNCHECKED_SPEED_MODE and app.safety is None
    assert speeds["r"] and min(speeds["r"]) == pytest.approx(15.0)  # never slowed although it knew
    assert len(kernel.collisions) == 1
    assert app.metrics()["safety_overrides"] == 0


def test_every_accident_of_a_v2x_run_has_a_cause(scenario_cache):
    """A short V2X run with the unchecked learners (many accidents): a cause per accident, counts adding up."""
    comm, app = mode_preset("v2x")
    cfg = RunConfig(kernel=KernelConfig(sim_time_s=60), seed=3, app=replace(app, safety=SafetyConfig(mode="off")),
                    comm=comm)
    record = run(cfg, cache_dir=scenario_cache).to_record()
    assert record["accidents"] > 0
    assert sum(record["accidents_by_cause"].values()) == record["accidents"] == len(record["collisions"])
    for c in record["collisions"]:
        assert c["cause"] in record["accidents_by_cause"]
        assert isinstance(c["same_lane_1s"], bool)
        for age in (c["collider_heard_victim_age_s"], c["victim_heard_collider_age_s"]):
            assert age is None or 0.0 <= age <= 60.0
    merge = [c for c in record["collisions"] if c["cause"] != "car_following"]
    heard = [c for c in merge if c["collider_heard_victim_age_s"] is not None or
             c["victim_heard_collider_age_s"] is not None]
    assert all(c["cause"] == "merge_known" for c in heard if min(
        a for a in (c["collider_heard_victim_age_s"], c["victim_heard_collider_age_s"]) if a is not None) <= 1.0)
    assert record["traffic"]["insertion_backlog"] >= 0 and record["traffic"]["mean_speed_m_s"] > 0
