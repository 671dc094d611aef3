"""Vehicle kinematics of one SUMO step as numpy arrays, read from libsumo subscriptions."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import libsumo
import numpy as np

#: The per-vehicle subscription: read once per step with getAllSubscriptionResults.
VEHICLE_VARS = (
    libsumo.VAR_POSITION,
    libsumo.VAR_SPEED,
    libsumo.VAR_ACCELERATION,
    libsumo.VAR_ANGLE,
    libsumo.VAR_LANE_ID,
    libsumo.VAR_ROAD_ID,
    libsumo.VAR_LEADER,
)


@dataclass(frozen=True, eq=False)
class Kinematics:
    """All vehicles in the network at `time_ns`; row i of every array is vehicle `ids[i]`.

    `leader_gap_m` is bumper to bumper (SUMO's leader distance plus the ego's minGap);
    `leader` is "" and `leader_gap_m` is +inf where no leader is within the look-ahead.
    `heading_deg` is SUMO's angle: 0 north, clockwise.
    """

    time_ns: int
    ids: tuple[str, ...]
    x_m: np.ndarray
    y_m: np.ndarray
    speed_m_s: np.ndarray
    accel_m_s2: np.ndarray
    heading_deg: np.ndarray
    lane: tuple[str, ...]
    edge: tuple[str, ...]
    leader: tuple[str, ...]
    leader_gap_m: np.ndarray

    def __len__(self) -> int:
        return len(self.ids)

    @cached_property
    def row(self) -> dict[str, int]:
        """Vehicle id -> row."""
        return {vid: i for i, vid in enumerate(self.ids)}

    @cached_property
    def leader_row(self) -> np.ndarray:
        """Row of each vehicle's leader (-1: no leader within the look-ahead)."""
        row = self.row
        return np.fromiter((row.get(lead, -1) for lead in self.leader), dtype=np.intp, count=len(self.ids))

    @cached_property
    def xy_m(self) -> np.ndarray:
        """Positions as an (n, 2) array."""
        return np.column_stack((self.x_m, self.y_m))


def read_kinematics(results: dict[str, dict[int, object]], time_ns: int, min_gap_m: float) -> Kinematics:
    """Convert `vehicle.getAllSubscriptionResults()` of VEHICLE_VARS into a Kinematics snapshot."""
    n = len(results)
    ids = tuple(results)
    rows = list(results.values())
    pos = np.array([r[libsumo.VAR_POSITION] for r in rows], dtype=float).reshape(n, 2)
    leaders = [r[libsumo.VAR_LEADER] for r in rows]
    leader_ids = tuple(lead[0] for lead in leaders)
    gap = np.fromiter((lead[1] for lead in leaders), dtype=float, count=n)
    has_leader = np.fromiter((bool(lid) for lid in leader_ids), dtype=bool, count=n)
    gap = np.where(has_leader, gap + min_gap_m, np.inf)
    return Kinematics(
        time_ns=time_ns,
        ids=ids,
        x_m=pos[:, 0].copy(),
        y_m=pos[:, 1].copy(),
        speed_m_s=np.fromiter((r[libsumo.VAR_SPEED] for r in rows), dtype=float, count=n),
        accel_m_s2=np.fromiter((r[libsumo.VAR_ACCELERATION] for r in rows), dtype=float, count=n),
        heading_deg=np.fromiter((r[libsumo.VAR_ANGLE] for r in rows), dtype=float, count=n),
        lane=tuple(r[libsumo.VAR_LANE_ID] for r in rows),
        edge=tuple(r[libsumo.VAR_ROAD_ID] for r in rows),
        leader=leader_ids,
        leader_gap_m=gap,
    )
