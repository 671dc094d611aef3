"""What happened on the road: a cause for every accident, and the throughput of the run.

Every SUMO step it notes each vehicle's lane (and since when it has been on it), the road it came
from (its first edge) and the speeds. At a collision the two vehicles' last lanes, sections and
origins give the cause: `car_following` when both came from the same road, else a merge conflict,
`merge_known` if either held a message of the other no older than the freshness horizon and
`merge_unknown` if not; `same_lane_1s` says whether they had shared one lane for the whole last
second (a plain rear-end). For each vehicle it also notes the age of the freshest message it held of
the other at that moment (None: never heard, or not a learner).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from cosim.kernel import Kernel
from cosim.kinematics import Kinematics
from cosim.sumo_bridge import CollisionEvent
from radios.units import NS_PER_S, ns_to_s
from scenarios.merge import road_section

CAUSES = ("car_following", "merge_known", "merge_unknown")
SAME_LANE_NS = NS_PER_S
#: Age of the latest message `receiver` holds from `sender` at `now_ns`, or None.
MessageAge = Callable[[str, str, int], int | None]


@dataclass(frozen=True)
class AccidentCause:
    """Why two vehicles collided, from what the road log saw until the step before."""

    cause: str  # car_following | merge_known | merge_unknown
    same_lane_1s: bool
    collider_section: str | None
    victim_section: str | None
    collider_heard_victim_age_s: float | None
    victim_heard_collider_age_s: float | None


def count_by_cause(causes: Sequence[AccidentCause]) -> dict[str, int]:
    """Accidents per cause (every cause listed, zeros included)."""
    return {c: sum(x.cause == c for x in causes) for c in CAUSES}


class RoadLog:
    """Lanes, origins and speeds of every vehicle, step by step; a cause for each collision."""

    def __init__(self, kernel: Kernel, freshness_ns: int, message_age_ns: MessageAge | None = None) -> None:
        self.freshness_ns = freshness_ns
        self.message_age_ns = message_age_ns
        self.causes: list[AccidentCause] = []
        self.speed_sum_m_s = 0.0
        self.vehicle_steps = 0
        self._lane: dict[str, tuple[str, int]] = {}  # vehicle -> (lane, on it since ns)
        self._origin: dict[str, str] = {}  # vehicle -> first edge
        kernel.hooks.stepped.append(self._on_step)
        kernel.hooks.arrived.append(self._on_arrived)
        # First, while the other hooks (the learners) still hold what the vehicles knew.
        kernel.hooks.collided.insert(0, self._on_collided)

    def _on_step(self, kin: Kinematics) -> None:
        now = kin.time_ns
        for vid, lane, edge in zip(kin.ids, kin.lane, kin.edge, strict=True):
            seen = self._lane.get(vid)
            if seen is None or seen[0] != lane:
                self._lane[vid] = (lane, now)
            if vid not in self._origin:
                self._origin[vid] = edge
        self.speed_sum_m_s += float(kin.speed_m_s.sum())
        self.vehicle_steps += len(kin)

    def _on_arrived(self, vehicle_ids: Sequence[str], time_ns: int) -> None:
        self._forget(vehicle_ids)

    def _forget(self, vehicle_ids: Sequence[str]) -> None:
        for vid in vehicle_ids:
            self._lane.pop(vid, None)
            self._origin.pop(vid, None)

    def _on_collided(self, events: Sequence[CollisionEvent]) -> None:
        for e in events:
            self.causes.append(self.cause(e))
        self._forget([v for e in events for v in (e.collider, e.victim)])

    def cause(self, event: CollisionEvent) -> AccidentCause:
        """The cause of one collision, from the last step both vehicles were seen."""
        now = event.time_ns
        a, b = self._lane.get(event.collider), self._lane.get(event.victim)
        same_lane = a is not None and b is not None and a[0] == b[0] and max(a[1], b[1]) <= now - SAME_LANE_NS
        ages = [self._age(event.collider, event.victim, now), self._age(event.victim, event.collider, now)]
        if self._origin.get(event.collider) == self._origin.get(event.victim):
            cause = "car_following"
        elif any(age is not None and age <= self.freshness_ns for age in ages):
            cause = "merge_known"
        else:
            cause = "merge_unknown"
        return AccidentCause(cause, same_lane, road_section(a[0]) if a else None, road_section(b[0]) if b else None,
                             *(None if age is None else ns_to_s(age) for age in ages))

    def _age(self, receiver: str, sender: str, now_ns: int) -> int | None:
        return None if self.message_age_ns is None else self.message_age_ns(receiver, sender, now_ns)

    @property
    def mean_speed_m_s(self) -> float:
        """Mean speed over every vehicle and SUMO step (NaN if the road stayed empty)."""
        return self.speed_sum_m_s / self.vehicle_steps if self.vehicle_steps else float("nan")
