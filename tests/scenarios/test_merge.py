"""The generated merge network matches Table II, and the cache follows the parameters."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import pytest

from radios.config import ConfigError
from scenarios.merge import (
    HIGHWAY_LEFT,
    HIGHWAY_RIGHT,
    MERGE_JUNCTION,
    RAMP,
    MergeConfig,
    build_merge,
    road_section,
)
from scenarios.registry import make


def _lanes(net_file) -> dict[str, ET.Element]:
    root = ET.parse(net_file).getroot()
    return {lane.get("id"): lane for lane in root.iter("lane")}


def test_table2_edge_lengths(tmp_path):
    files = build_merge(MergeConfig(), tmp_path)
    lanes = _lanes(files.net_file)
    for edge, length in ((HIGHWAY_LEFT, 600.0), (HIGHWAY_RIGHT, 200.0), (RAMP, 300.0)):
        assert abs(float(lanes[f"{edge}_0"].get("length")) - length) <= 1.0


def test_merge_junction_joins_ramp_and_highway_at_45_degrees(tmp_path):
    files = build_merge(MergeConfig(), tmp_path)
    root = ET.parse(files.net_file).getroot()
    junction = next(j for j in root.iter("junction") if j.get("id") == MERGE_JUNCTION)
    assert set(junction.get("incLanes").split()) == {f"{HIGHWAY_LEFT}_0", f"{RAMP}_0"}
    connections = {(c.get("from"), c.get("to")) for c in root.iter("connection") if not c.get("from").startswith(":")}
    assert (HIGHWAY_LEFT, HIGHWAY_RIGHT) in connections and (RAMP, HIGHWAY_RIGHT) in connections

    def direction(lane_id: str) -> float:
        pts = [tuple(map(float, p.split(","))) for p in _lanes(files.net_file)[lane_id].get("shape").split()]
        (x0, y0), (x1, y1) = pts[0], pts[-1]
        return math.degrees(math.atan2(y1 - y0, x1 - x0))

    assert direction(f"{RAMP}_0") - direction(f"{HIGHWAY_LEFT}_0") == pytest.approx(45.0, abs=1.0)


def test_every_lane_a_vehicle_can_be_on_lies_on_one_road_section(tmp_path):
    files = build_merge(MergeConfig(highway_lanes=2), tmp_path)
    lanes = _lanes(files.net_file)
    sections = {lane: road_section(lane) for lane in lanes}
    assert {sections[f"{HIGHWAY_LEFT}_1"], sections[f"{RAMP}_0"], sections[f"{HIGHWAY_RIGHT}_0"]} == {
        "highway_before", "ramp", "highway_after"}
    internal = [lane for lane in lanes if lane.startswith(f":{MERGE_JUNCTION}_")]
    assert internal and {sections[lane] for lane in internal} == {"junction"}
    assert None not in sections.values()  # every lane of the network, internal ones included
    assert road_section("elsewhere_0") is None


def test_lane_count_is_configurable(tmp_path):
    files = build_merge(MergeConfig(highway_lanes=2), tmp_path)
    lanes = _lanes(files.net_file)
    assert f"{HIGHWAY_LEFT}_1" in lanes and f"{RAMP}_1" not in lanes


def test_routes_carry_the_configured_flows(tmp_path):
    files = build_merge(MergeConfig(flow_rate_veh_h=1800, departure_speed_m_s=12.5), tmp_path)
    flows = {f.get("id"): f for f in ET.parse(files.route_file).getroot().iter("flow")}
    assert flows["ramp"].get("period") == f"exp({1800 / 3600:.9g})"
    assert flows["ramp"].get("departSpeed") == "12.5"
    assert flows["highway"].get("period") == f"exp({2250 / 3600:.9g})"
    assert flows["highway"].get("departSpeed") == "15"
    assert {f.get("departLane") for f in flows.values()} == {"free"}
    vtype = next(ET.parse(files.route_file).getroot().iter("vType"))
    assert (vtype.get("accel"), vtype.get("decel"), vtype.get("maxSpeed"), vtype.get("length")) == (
        "1.5", "1.5", "20", "5")


def test_cache_is_reused_and_regenerated_on_change(tmp_path):
    first = build_merge(MergeConfig(), tmp_path)
    stamp = first.net_file.stat().st_mtime_ns
    again = build_merge(MergeConfig(), tmp_path)
    assert again == first and again.net_file.stat().st_mtime_ns == stamp
    changed = build_merge(MergeConfig(flow_rate_veh_h=1000), tmp_path)
    assert changed.route_file != first.route_file
    assert 'period="exp(0.277777778)"' in changed.route_file.read_text()


@pytest.mark.parametrize(("field", "value"), [
    ("flow_rate_veh_h", -1.0), ("departure_speed_m_s", 25.0), ("departure_speed_m_s", -0.5),
    ("ramp_m", 0.0), ("highway_lanes", 0), ("merge_angle_deg", 90.0), ("flow_rate_veh_h", float("nan")),
])
def test_bad_values_name_the_field(field, value):
    with pytest.raises(ConfigError, match=field):
        MergeConfig(**{field: value})


def test_registry_rejects_unknown_ids_and_fields():
    with pytest.raises(ConfigError, match="scenario"):
        make("merge-v0")
    with pytest.raises(ConfigError, match="override"):
        make(flow=3)
    assert make(flow_rate_veh_h=1000).flow_rate_veh_h == 1000
