"""The safety layer: caps every learner's commanded speed at what is safe given what the vehicle knows.

`informed` caps the learner's speed v + a * dt at the Krauss safe speed against its radar leader
(the same-lane leader within `sensor_range_m`, SUMO's getLeader as the sensor) and against
"virtual leaders": the other-road vehicles before the merge that it knows of from received
awareness messages only, mapped onto its own approach by distance to the merge point (the
virtual-vehicle mapping of cooperative merging, Rios-Torres and Malikopoulos, IEEE T-ITS 2017).
Braking is bounded by `emergency_decel_m_s2`. A vehicle that heard nothing of the other road has
no virtual leader: only its radar protects it. `sumo` leaves the cap to SUMO (speed mode 1, Flow's
"obey_safe_speed": safe speed against the true leader, right of way not regarded); `off` is no cap
at all (speed mode 32), the learner alone. The paper describes no safety layer; its toolchain, Flow,
runs every vehicle with `sumo`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cosim.awareness import RoadCode
from cosim.kinematics import Kinematics
from cosim.knowledge import Knowledge
from cosim.merge_gap import MergeGeometry, before_merge, other_road_vehicles
from cosim.sumo_bridge import SAFE_SPEED_MODE, UNCHECKED_SPEED_MODE
from radios.config import ConfigError, check_choice, check_positive, check_range

SAFETY_MODES = ("informed", "sumo", "off")
MERGE_RULES = ("priority", "first_come")
JUNCTION_MODELS = ("point", "lanes")
YIELD_POINTS = ("at_once", "stop_line")
PRECEDENCES = ("rule", "radar")
#: The `informed` layer's model choices beyond its mode (each tagged in its label when not the default).
LAYER_CHOICES = ("yield_at", "junction", "precedence")


@dataclass(frozen=True)
class SafetyConfig:
    """Which safety layer caps the learners' speeds, and how the `informed` one works.

    `merge_rule` says which known other-road vehicle a vehicle before the merge follows virtually:
    `priority` (default) gives the highway the right of way, as SUMO's junction model and real
    merges do: a ramp vehicle follows every highway vehicle due at the merge point before it plus
    `ramp_yield_margin_s`; a highway vehicle follows only a ramp vehicle already within
    `committed_distance_m` of the merge point and nearer to it than itself. `first_come` follows
    every vehicle predicted to reach the merge point first (arrival-time ties: the ramp yields).

    `junction` says where a vehicle stops counting as before the merge, for the layer and for what the
    vehicles report and observe: `point` (default; every committed record) once it enters the junction,
    whose internal lanes count as after the merge; `lanes` once it passes the merge point (the junction's
    centre), so that the vehicles on the junction's two internal lanes remain each other's virtual leaders
    (`lanes` removed 5 of the 6 V2X junction accidents of Fig. 6 when their runs were repeated: README).

    `yield_at` says where a vehicle waits for a foe it follows that is not ahead of it on its approach (the
    foe's rear, mapped, is behind the ego's front: it is farther from the merge point but due there
    first): `at_once` (default; every committed record) follows it at that negative gap, which brakes the
    ego where it is, and a standing ego (its arrival time taken at merge_gap.MIN_SPEED_M_S) then counts every
    foe as due first: a ramp vehicle braked to a stop 290 m before the merge waits there for good, so
    that the ramp stays blocked behind it. `stop_line` waits at the end of the ego's approach lane
    instead (a standing obstacle there), as a yielding driver and SUMO's junction model do, and follows
    as a virtual leader only a foe ahead of it.

    `precedence` says who goes first where the merge rule and the radar disagree. The radar (SUMO's leader
    relation) orders the two vehicles on the junction's converging internal lanes along those lanes, the merge
    rule by their straight-line distance to the junction's centre, and the rule is re-evaluated every step: a
    ramp vehicle that entered the junction first can be made to yield to a highway vehicle whose radar leader
    it is, and each then waits for the other for good (Fig. 7's frozen runs: README). `rule` (default; every
    committed record) follows whomever the rule says; `radar` follows no foe whose radar leader is the ego:
    that foe already follows the ego, on the radar's order.
    """

    mode: str = "informed"
    emergency_decel_m_s2: float = 4.5
    sensor_range_m: float = 150.0
    merge_rule: str = "priority"
    ramp_yield_margin_s: float = 1.0
    committed_distance_m: float = 30.0
    junction: str = "point"
    yield_at: str = "at_once"
    precedence: str = "rule"

    def __post_init__(self) -> None:
        check_choice("safety", self.mode, SAFETY_MODES)
        check_range("emergency_decel_m_s2", self.emergency_decel_m_s2, 1e-3, 100.0)
        check_range("sensor_range_m", self.sensor_range_m, 1e-3, 10_000.0)
        check_choice("merge_rule", self.merge_rule, MERGE_RULES)
        check_range("ramp_yield_margin_s", self.ramp_yield_margin_s, 0.0, 60.0)
        check_positive("committed_distance_m", self.committed_distance_m)
        check_choice("junction", self.junction, JUNCTION_MODELS)
        check_choice("yield_at", self.yield_at, YIELD_POINTS)
        check_choice("precedence", self.precedence, PRECEDENCES)

    @property
    def label(self) -> str:
        """The layer's name in sweep keys, tables and model files: its mode, then `-stopline` for `yield_at`
        stop_line, `-lanes` for `junction` lanes and `-radar` for `precedence` radar (what a fleet does and
        learns depends on each)."""
        return (self.mode + ("-stopline" if self.yield_at == "stop_line" else "")
                + ("-lanes" if self.junction == "lanes" else "") + ("-radar" if self.precedence == "radar" else ""))

    @classmethod
    def from_label(cls, label: str) -> SafetyConfig:
        """The layer a `label` names (its other fields the defaults); ConfigError naming `safety` otherwise."""
        mode, *flags = label.split("-")
        config = cls(mode=mode, yield_at="stop_line" if "stopline" in flags else cls.yield_at,
                     junction="lanes" if "lanes" in flags else cls.junction,
                     precedence="radar" if "radar" in flags else cls.precedence)
        if config.label != label:
            raise ConfigError("safety", label, f"one of {', '.join(SAFETY_MODES)}, optionally followed by "
                              "-stopline, then -lanes, then -radar")
        return config

    @property
    def speed_mode(self) -> int:
        """The SUMO speed mode of the learners under this layer."""
        return SAFE_SPEED_MODE if self.mode == "sumo" else UNCHECKED_SPEED_MODE


def krauss_safe_speed(gap_m: np.ndarray, leader_speed_m_s: np.ndarray, speed_m_s: np.ndarray, tau_s: float,
                      decel_m_s2: float) -> np.ndarray:
    """Krauss's safe speed (S. Krauss, PhD thesis, DLR 1998, Eq. 2.2; also Phys. Rev. E 55, 1997):

    v_safe = v_l + (g - v_l tau) / ((v_l + v) / (2 b) + tau), the highest speed from which the
    follower can still stop behind a leader braking at b, after a reaction time tau. Never below 0.
    """
    v_l = np.asarray(leader_speed_m_s, dtype=np.float64)
    safe = v_l + (gap_m - v_l * tau_s) / ((v_l + speed_m_s) / (2.0 * decel_m_s2) + tau_s)
    return np.maximum(safe, 0.0)


@dataclass
class SafetyTotals:
    """How often the layer overrode the learners (per learner and SUMO step)."""

    commands: int = 0
    overrides: int = 0


class SafetyLayer:
    """The `informed` cap, vectorised over the fleet; every SUMO step, from what each vehicle knows."""

    def __init__(self, config: SafetyConfig, geometry: MergeGeometry, *, step_s: float, vehicle_length_m: float,
                 min_gap_m: float, max_speed_m_s: float, freshness_ns: int) -> None:
        self.config = config
        self.geometry = geometry
        self.step_s = step_s
        self.vehicle_length_m = vehicle_length_m
        self.min_gap_m = min_gap_m
        self.max_speed_m_s = max_speed_m_s
        self.freshness_ns = freshness_ns
        self.totals = SafetyTotals()

    def commanded_speeds(self, kin: Kinematics, rows: np.ndarray, slots: np.ndarray, wanted_m_s: np.ndarray,
                         knowledge: Knowledge) -> np.ndarray:
        """The capped speeds of the learners at `rows` (slots `slots`) of this step's kinematics."""
        speed = kin.speed_m_s[rows]
        leader = kin.leader_row[rows]
        radar_speed = np.where(leader >= 0, kin.speed_m_s[leader], 0.0)
        road = self.geometry.roads([kin.edge[i] for i in rows])
        distance = self.geometry.distance_to_merge_m(kin.x_m[rows], kin.y_m[rows])
        approaching = np.flatnonzero(before_merge(road) & (distance > 0.0))
        virtual_gap = np.full((rows.size, knowledge.capacity), np.inf)  # (past the merge: no virtual leader)
        virtual_speed = np.zeros_like(virtual_gap)
        if approaching.size:
            followers = (self.radar_followers(kin, rows[approaching], rows, slots, knowledge.capacity)
                         if self.config.precedence == "radar" else None)
            virtual_gap[approaching], virtual_speed[approaching] = self.virtual_leaders(
                knowledge, slots[approaching], road[approaching], distance[approaching], speed[approaching],
                kin.time_ns, followers=followers)
        return self.cap(wanted_m_s, speed, kin.leader_gap_m[rows], radar_speed, virtual_gap, virtual_speed)

    def cap(self, wanted_m_s: np.ndarray, speed_m_s: np.ndarray, radar_gap_m: np.ndarray,
            radar_speed_m_s: np.ndarray, virtual_gap_m: np.ndarray, virtual_speed_m_s: np.ndarray) -> np.ndarray:
        """The commanded speeds: min(wanted, the vehicle's top speed, safe vs radar leader, safe vs each
        virtual leader), braking at most `emergency_decel_m_s2`. Gaps are bumper to bumper (+inf: none);
        virtual ones (n, k). (SUMO's speed mode 32 regards no top speed: the layer does.)"""
        b, tau = self.config.emergency_decel_m_s2, self.step_s
        radar = np.where(radar_gap_m <= self.config.sensor_range_m, radar_gap_m, np.inf)
        safe = krauss_safe_speed(radar - self.min_gap_m, radar_speed_m_s, speed_m_s, tau, b)
        if virtual_gap_m.size:
            virtual = krauss_safe_speed(virtual_gap_m - self.min_gap_m, virtual_speed_m_s, speed_m_s[:, None],
                                        tau, b)
            safe = np.minimum(safe, virtual.min(axis=1))
        safe = np.minimum(safe, self.max_speed_m_s)
        commanded = np.maximum(np.minimum(wanted_m_s, safe), np.maximum(speed_m_s - b * tau, 0.0))
        self.totals.commands += int(wanted_m_s.size)
        self.totals.overrides += int(np.count_nonzero(commanded < wanted_m_s))
        return commanded

    def radar_followers(self, kin: Kinematics, ego_rows: np.ndarray, rows: np.ndarray, slots: np.ndarray,
                        capacity: int) -> np.ndarray:
        """(len(ego_rows), capacity) mask: the learner in each slot (the learners present are at `rows`,
        `slots`) has the ego as its radar leader, within `sensor_range_m`."""
        sensed = kin.leader_gap_m[rows] <= self.config.sensor_range_m
        leader_of_slot = np.full(capacity, -1, dtype=np.intp)
        leader_of_slot[slots] = np.where(sensed, kin.leader_row[rows], -1)
        return leader_of_slot[None, :] == ego_rows[:, None]

    def virtual_leaders(self, knowledge: Knowledge, slots: np.ndarray, road: np.ndarray, distance_m: np.ndarray,
                        speed_m_s: np.ndarray, now_ns: int, followers: np.ndarray | None = None
                        ) -> tuple[np.ndarray, np.ndarray]:
        """(gap_m, speed_m_s), each (len(slots), capacity): every known other-road vehicle that each
        vehicle before the merge follows virtually, its rear mapped onto the ego's approach by distance
        to the merge point (gap +inf where none). A vehicle still counts until its rear clears the merge
        point, by its message extrapolated at its reported speed. `followers` (same shape; `precedence`
        radar) masks the foes that follow the ego on their radar: the ego never follows them."""
        length = self.vehicle_length_m
        foes = other_road_vehicles(self.geometry, knowledge, slots, road, now_ns, self.freshness_ns,
                                   clearance_m=length)
        ego_d = distance_m[:, None]
        ego_t = self.geometry.arrival_time_s(distance_m, speed_m_s)[:, None]
        foe_t = self.geometry.arrival_time_s(foes.remaining_m, foes.speed_m_s)
        on_ramp = (road == RoadCode.RAMP)[:, None]
        if self.config.merge_rule == "first_come":
            follow = (foe_t < ego_t) | ((foe_t == ego_t) & on_ramp)
        else:
            near = self.config.committed_distance_m
            ramp_committed = np.where(on_ramp, (ego_d <= near) & (ego_d < foes.remaining_m),
                                      (foes.remaining_m <= near) & (foes.remaining_m < ego_d))
            # One predicate for both sides: the highway follows a committed ramp vehicle, which then
            # does not yield to it; otherwise the ramp yields to what is due before it (+ margin).
            follow = np.where(on_ramp, ~ramp_committed & (foe_t <= ego_t + self.config.ramp_yield_margin_s),
                              ramp_committed)
        follow &= foes.known
        if followers is not None:
            follow &= ~followers
        gap = np.where(follow, ego_d - foes.remaining_m - length, np.inf)
        if self.config.yield_at == "at_once":
            return gap, foes.speed_m_s
        # Due first, yet not ahead: wait for it at the stop line, a standing obstacle there (past the stop line,
        # on the junction under `lanes`, that gap is negative: the ego brakes as hard as allowed, as at_once).
        wait = gap < 0.0
        stop_gap = (distance_m - self.geometry.stop_line_m(road))[:, None]
        return np.where(wait, stop_gap, gap), np.where(wait, 0.0, foes.speed_m_s)
