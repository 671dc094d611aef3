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

from cosim.knowledge import SPEED, Knowledge, X, Y
from cosim.messages import RoadCode
from radios.units import NS_PER_S
from scenarios.merge import HIGHWAY_LEFT, MERGE_JUNCTION, RAMP

#: Below this speed the predicted arrival time is taken at this speed (a standing vehicle is "far").
MIN_SPEED_M_S = 0.5


@dataclass(frozen=True)
class MergeGeometry:
    """Where the merge point is, and which edge is which road."""

    merge_x_m: float
    merge_y_m: float

    def roads(self, edges: Sequence[str]) -> np.ndarray:
        """RoadCode per vehicle from its SUMO edge (junction-internal edges count as after the merge)."""
        code = {HIGHWAY_LEFT: RoadCode.HIGHWAY_BEFORE_MERGE, RAMP: RoadCode.RAMP}
        return np.fromiter((code.get(e, RoadCode.AFTER_MERGE) for e in edges), dtype=np.int8, count=len(edges))

    def time_to_merge_s(self, x_m: np.ndarray, y_m: np.ndarray, speed_m_s: np.ndarray) -> np.ndarray:
        """Remaining straight-line distance to the merge point over speed (both approaches are straight)."""
        distance = np.hypot(self.merge_x_m - x_m, self.merge_y_m - y_m)
        return distance / np.maximum(speed_m_s, MIN_SPEED_M_S)


def before_merge(road: np.ndarray) -> np.ndarray:
    return road != RoadCode.AFTER_MERGE


def merge_conflict_gap(geometry: MergeGeometry, knowledge: Knowledge, rows: np.ndarray, ego_road: np.ndarray,
                       ego_time_s: np.ndarray, now_ns: int, freshness_ns: int) -> tuple[np.ndarray, np.ndarray]:
    """(gap_s, known) for the receivers `rows` (slots before the merge), from what they received."""
    if rows.size == 0:
        return np.empty(0), np.empty(0, dtype=bool)
    fresh = knowledge.fresh(rows, now_ns, freshness_ns)
    road = knowledge.road[rows]
    other = fresh & before_merge(road) & (road != ego_road[:, None])
    age_s = (now_ns - knowledge.timestamp_ns[rows]) / NS_PER_S
    speed = knowledge.values[SPEED][rows]
    x, y = knowledge.values[X][rows], knowledge.values[Y][rows]
    remaining = np.hypot(geometry.merge_x_m - x, geometry.merge_y_m - y) - speed * age_s
    other &= remaining > 0  # already past the merge point by now
    their_time = np.maximum(remaining, 0.0) / np.maximum(speed, MIN_SPEED_M_S)
    gap = np.where(other, np.abs(ego_time_s[:, None] - their_time), np.inf)
    return gap.min(axis=1), other.any(axis=1)


def geometry_from_net(net_file: str | PathLike[str]) -> MergeGeometry:
    """The merge point of a generated merge network: its merge junction's position."""
    for junction in ET.parse(net_file).getroot().iter("junction"):
        if junction.get("id") == MERGE_JUNCTION:
            return MergeGeometry(float(junction.get("x")), float(junction.get("y")))
    raise ValueError(f"{net_file}: no junction {MERGE_JUNCTION!r}")
