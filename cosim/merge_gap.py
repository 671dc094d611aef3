"""The merge conflict gap: how far apart in time the ego and the nearest other-road vehicle reach the merge.

For a vehicle before the merge point (on the highway's left part or on the ramp), the gap is
min over other-road vehicles s of |t_ego - t_s|, where t = remaining distance to the merge
point / speed. The other vehicles are known only from received awareness messages: each
position is extrapolated at its reported speed from its timestamp to now (constant-velocity
prediction, as cooperative-awareness applications do with CAMs, ETSI EN 302 637-2). With no
fresh message from the other road, the gap is unknown.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from os import PathLike

import numpy as np

from cosim.awareness import RoadCode
from cosim.knowledge import SPEED, Knowledge, X, Y
from radios.units import NS_PER_S
from scenarios.merge import HIGHWAY_LEFT, MERGE_JUNCTION, RAMP

#: Below this speed the predicted arrival time is taken at this speed (a standing vehicle is "far").
MIN_SPEED_M_S = 0.5
#: The road code of each approach's edge (every other edge is after the merge).
APPROACHES = {HIGHWAY_LEFT: RoadCode.HIGHWAY_BEFORE_MERGE, RAMP: RoadCode.RAMP}


@dataclass(frozen=True)
class MergeGeometry:
    """Where the merge point is, and which edge is which road."""

    merge_x_m: float
    merge_y_m: float
    #: Junction-internal edges that count as the approach they come from (edge id, RoadCode); the others,
    #: all of them by default, count as after the merge.
    internal_approaches: tuple[tuple[str, int], ...] = ()
    #: Where each approach's lane ends (its stop line), in metres before the merge point (RoadCode, m); an
    #: approach not listed ends at the merge point.
    stop_lines: tuple[tuple[int, float], ...] = ()

    def roads(self, edges: Sequence[str]) -> np.ndarray:
        """RoadCode per vehicle from its SUMO edge."""
        code = {**APPROACHES, **dict(self.internal_approaches)}
        return np.fromiter((code.get(e, RoadCode.AFTER_MERGE) for e in edges), dtype=np.int8, count=len(edges))

    def stop_line_m(self, road: np.ndarray) -> np.ndarray:
        """The distance from the merge point of each vehicle's stop line (by its RoadCode)."""
        line = dict(self.stop_lines)
        return np.fromiter((line.get(int(r), 0.0) for r in road), dtype=np.float64, count=len(road))

    def distance_to_merge_m(self, x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
        """Remaining straight-line distance to the merge point (both approaches are straight), negative past
        it (the merged road leaves the junction towards +x)."""
        distance = np.hypot(self.merge_x_m - x_m, self.merge_y_m - y_m)
        return np.where(x_m > self.merge_x_m, -distance, distance)

    def time_to_merge_s(self, x_m: np.ndarray, y_m: np.ndarray, speed_m_s: np.ndarray) -> np.ndarray:
        """Remaining distance to the merge point over speed."""
        return self.arrival_time_s(self.distance_to_merge_m(x_m, y_m), speed_m_s)

    @staticmethod
    def arrival_time_s(distance_m: np.ndarray, speed_m_s: np.ndarray) -> np.ndarray:
        """Time to cover `distance_m` at the current speed (at least MIN_SPEED_M_S)."""
        return np.maximum(distance_m, 0.0) / np.maximum(speed_m_s, MIN_SPEED_M_S)


def before_merge(road: np.ndarray) -> np.ndarray:
    return road != RoadCode.AFTER_MERGE


@dataclass(frozen=True)
class OtherRoadVehicles:
    """What each receiver knows of the vehicles of the other road, as (receivers, capacity) arrays."""

    known: np.ndarray  # a fresh message, sent before the merge from the other road, not yet cleared
    remaining_m: np.ndarray  # distance to the merge point now, extrapolated from the message
    speed_m_s: np.ndarray  # the reported speed


def other_road_vehicles(geometry: MergeGeometry, knowledge: Knowledge, rows: np.ndarray, ego_road: np.ndarray,
                        now_ns: int, freshness_ns: int, clearance_m: float = 0.0) -> OtherRoadVehicles:
    """The other-road vehicles the receivers `rows` know of: each position is extrapolated at its
    reported speed from its timestamp to now; one counts until it is `clearance_m` past the merge point."""
    fresh = knowledge.fresh(rows, now_ns, freshness_ns)
    road = knowledge.road[rows]
    other = fresh & before_merge(road) & (road != ego_road[:, None])
    age_s = (now_ns - knowledge.timestamp_ns[rows]) / NS_PER_S
    speed = knowledge.values[SPEED][rows]
    x, y = knowledge.values[X][rows], knowledge.values[Y][rows]
    remaining = geometry.distance_to_merge_m(x, y) - speed * age_s
    return OtherRoadVehicles(other & (remaining > -clearance_m), remaining, speed)


def merge_conflict_gap(geometry: MergeGeometry, knowledge: Knowledge, rows: np.ndarray, ego_road: np.ndarray,
                       ego_time_s: np.ndarray, now_ns: int, freshness_ns: int) -> tuple[np.ndarray, np.ndarray]:
    """(gap_s, known) for the receivers `rows` (slots before the merge), from what they received."""
    if rows.size == 0:
        return np.empty(0), np.empty(0, dtype=bool)
    foes = other_road_vehicles(geometry, knowledge, rows, ego_road, now_ns, freshness_ns)
    their_time = geometry.arrival_time_s(foes.remaining_m, foes.speed_m_s)
    gap = np.where(foes.known, np.abs(ego_time_s[:, None] - their_time), np.inf)
    return gap.min(axis=1), foes.known.any(axis=1)


def geometry_from_net(net_file: str | PathLike[str], internal_as_approach: bool = False) -> MergeGeometry:
    """The merge point of a generated merge network: its merge junction's position, and each approach's
    stop line (where its lane's shape ends, at the junction's edge); with `internal_as_approach`, the
    junction's internal edges (the `via` of each approach's connection to the merged road) count as the
    approach they come from."""
    root = ET.parse(net_file).getroot()
    internal: tuple[tuple[str, int], ...] = ()
    if internal_as_approach:  # a via lane ":merge_0_0" is lane 0 of the internal edge ":merge_0"
        internal = tuple((c.get("via").rsplit("_", 1)[0], int(APPROACHES[c.get("from")]))
                         for c in root.iter("connection") if c.get("from") in APPROACHES and c.get("via"))
    junction = next((j for j in root.iter("junction") if j.get("id") == MERGE_JUNCTION), None)
    if junction is None:
        raise ValueError(f"{net_file}: no junction {MERGE_JUNCTION!r}")
    x, y = float(junction.get("x")), float(junction.get("y"))
    ends = {edge.get("id"): edge.find("lane").get("shape").split()[-1] for edge in root.iter("edge")
            if edge.get("id") in APPROACHES}
    stop_lines = tuple((int(APPROACHES[e]), float(np.hypot(*(np.array(end.split(","), float) - (x, y)))))
                       for e, end in sorted(ends.items()))
    return MergeGeometry(x, y, internal, stop_lines)
