"""Algorithm 1 on every learning vehicle, vectorised over the fleet; also the kernel's controller.

Every t_u each learner (1) observes its state and the reward of Eq. (1), (2) builds its
awareness message, (3) hands it to the channel (802.11p and/or LTE by its OBU, or none, or
the oracle), (4) updates its Q-table with the federated model (Algorithm 2) of what it
received since its last update and is still fresh, and (5) chooses its next action, which
the kernel applies every SUMO step with SUMO's safety checks off. A vehicle uses only what
it sensed itself (its leader by on-board ranging) and what it received, when it arrived.
Who is who lives in `cosim.fleet`, what was received in `cosim.inbox`, step (4) in `cosim.fedavg`, the speed
cap in `cosim.safety`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cosim.appconfig import AppConfig
from cosim.awareness import MESSAGE, Frames
from cosim.channels import Channel
from cosim.fedavg import FleetFederation
from cosim.fleet import FleetRegistry
from cosim.inbox import Inbox
from cosim.kernel import Kernel
from cosim.kinematics import Kinematics
from cosim.knowledge import NEVER, Knowledge
from cosim.learners import learner_kind
from cosim.merge_gap import MergeGeometry, before_merge, merge_conflict_gap
from cosim.metrics import CommMetrics
from cosim.reward import step_reward
from cosim.safety import SafetyLayer
from cosim.sumo_bridge import CollisionEvent
from radios.units import ns_to_s, s_to_ns

#: Below this speed the time headway is infinite (a standing vehicle cannot reach its leader).
STANDSTILL_M_S = 0.1
#: Credit `shielded`: a speed this near what the chosen action gives (clipped to [0, top speed]) was not capped
#: by the layer (far below the 0.15 m/s one step of the gentlest action changes).
UNCAPPED_TOLERANCE_M_S = 1e-3


@dataclass
class AppTotals:
    """Running totals of the learners, for the run's metrics."""

    learners: int = 0
    human_driven: int = 0
    updates: int = 0
    cumulative_reward: float = 0.0
    collided_learners: int = 0
    merge_gap_known: int = 0
    merge_gap_asked: int = 0


@dataclass(frozen=True)
class Update:
    """One t_u of Algorithm 1 as the learners saw it: who updated, what they observed (`observe`), the
    federated scalars they learnt with (Algorithm 2) and the actions they chose."""

    time_ns: int
    slots: np.ndarray
    observation: dict[str, np.ndarray]
    fed_reward: np.ndarray
    fed_learning_rate: np.ndarray
    fed_discount: np.ndarray
    action: np.ndarray


class FleetApplication:
    """The learners of one run: their slots in a `cosim.learner.Learner`, knowledge of each other, current actions."""

    def __init__(self, kernel: Kernel, config: AppConfig, geometry: MergeGeometry, channel: Channel,
                 rng: np.random.Generator, *, max_accel_m_s2: float, max_decel_m_s2: float,
                 vehicle_length_m: float, min_gap_m: float, max_speed_m_s: float) -> None:
        self.t_u_ns = s_to_ns(config.t_u_s)
        self.steps_per_update = max(1, self.t_u_ns // kernel.config.step_ns)  # RunConfig checks the multiple
        decision_ns = self.t_u_ns if config.decision_s is None else s_to_ns(config.decision_s)
        self.updates_per_decision = decision_ns // self.t_u_ns  # AppConfig checks the multiple
        self.decision_s = ns_to_s(decision_ns)
        self._updates = 0
        self.config = config
        self.geometry = geometry
        self.channel = channel
        self.rng = rng
        self.freshness_ns = s_to_ns(config.freshness_s)
        self.action_accel = np.array([-max_decel_m_s2, 0.0, max_accel_m_s2])
        self.step_s = kernel.config.step_s
        self.max_speed_m_s = max_speed_m_s  # also the desired speed of the `flow_merge` reward
        self.safety = SafetyLayer(config.safety, geometry, step_s=self.step_s, vehicle_length_m=vehicle_length_m,
                                  min_gap_m=min_gap_m, max_speed_m_s=max_speed_m_s,
                                  freshness_ns=self.freshness_ns) \
            if config.safety.mode == "informed" else None
        self.learner = learner_kind(config.learner).make(config.qlearning, config.states.n_states)
        self.knowledge = Knowledge(self.learner.capacity)
        self.totals = AppTotals()
        self.comm_metrics = CommMetrics()
        self.fleet = FleetRegistry()
        self.federation = FleetFederation(config.fedavg, frozen=self.learner.frozen, pooled=channel.ideal,
                                          freshness_ns=self.freshness_ns)
        self.inbox = Inbox(self.fleet, self.knowledge, self.federation, self.comm_metrics)
        self._grow_slot_arrays(self.learner.capacity)
        self._step = 0
        self.last_update: Update | None = None
        kernel.controller = self
        kernel.hooks.collided.append(self._on_collided)
        kernel.hooks.arrived.append(self._on_arrived)
        kernel.hooks.stepped.append(self._on_step)
        self.kernel = kernel

    # --- slots ------------------------------------------------------------------------------------

    def _grow_slot_arrays(self, capacity: int) -> None:
        old = getattr(self, "prev_state", np.empty(0, dtype=np.int64)).size
        if capacity <= old:
            return
        extra = capacity - old

        def pad(name: str, fill: float | int, dtype: type) -> None:
            current = getattr(self, name, np.empty(0, dtype=dtype))
            setattr(self, name, np.concatenate([current, np.full(extra, fill, dtype=dtype)]))

        pad("prev_state", -1, np.int64)
        pad("prev_action", 1, np.int64)
        pad("accel", 0.0, np.float64)
        pad("last_update_ns", -1, np.int64)
        pad("own_reward", 0.0, np.float64)
        pad("decided_speed", 0.0, np.float64)  # each learner's speed at its last decision (credit "made")
        self.knowledge.ensure(capacity)

    # --- controller interface ---------------------------------------------------------------------

    def adopt(self, vehicle_ids: Sequence[str]) -> Sequence[str]:
        """Departing vehicles become learners with probability `penetration`; the others stay human."""
        is_learner = self.rng.random(len(vehicle_ids)) < self.config.penetration
        learners = [v for v, keep in zip(vehicle_ids, is_learner, strict=True) if keep]
        self.totals.learners += len(learners)
        self.totals.human_driven += len(vehicle_ids) - len(learners)
        if not learners:
            return ()
        slots = self.learner.add(len(learners), self.rng)
        self._grow_slot_arrays(self.learner.capacity)
        nodes = self.fleet.join(learners, slots)
        self.knowledge.forget(slots)
        self.prev_state[slots] = -1
        self.accel[slots] = 0.0
        self.last_update_ns[slots] = self.kernel.now_ns
        self.own_reward[slots] = 0.0
        self.channel.attach(slots, nodes)
        return learners

    @property
    def speed_mode(self) -> int:
        """The SUMO speed mode of the learners: the safety layer's."""
        return self.config.safety.speed_mode

    def accelerations(self, kin: Kinematics) -> tuple[np.ndarray, np.ndarray]:
        """The learners' actions, capped by the `informed` safety layer (if any) at what each knows is safe."""
        rows, slots = self.fleet.rows(kin)
        accel = self.accel[slots]
        if self.safety is None or rows.size == 0:
            return rows, accel
        speed = kin.speed_m_s[rows]
        wanted = np.maximum(speed + accel * self.step_s, 0.0)
        commanded = self.safety.commanded_speeds(kin, rows, slots, wanted, self.knowledge)
        return rows, (commanded - speed) / self.step_s

    # --- lifecycle --------------------------------------------------------------------------------

    def _leave(self, vehicle_ids: Sequence[str]) -> np.ndarray:
        slots = self.fleet.leave(vehicle_ids)
        if slots.size:
            self.channel.detach(slots)
            self.learner.remove(slots)
        return slots

    def _on_collided(self, events: Sequence[CollisionEvent]) -> None:
        slot_of = self.fleet.slot_of
        crashed = list(dict.fromkeys(v for e in events for v in (e.collider, e.victim) if v in slot_of))
        slots = np.array([slot_of[v] for v in crashed], dtype=np.int64)
        if slots.size == 0:
            return
        learned = slots[self.prev_state[slots] >= 0]
        penalty = self.config.collision_reward
        if learned.size:
            self.totals.updates += self.learner.update(learned, self.prev_state[learned], self.prev_action[learned],
                                                       np.full(learned.size, penalty), self.prev_state[learned],
                                                       terminal=True)
        self.totals.cumulative_reward += penalty * slots.size
        self.totals.collided_learners += slots.size
        self._leave(crashed)

    def _on_arrived(self, vehicle_ids: Sequence[str], time_ns: int) -> None:
        self._leave(vehicle_ids)

    # --- Algorithm 1 ------------------------------------------------------------------------------

    def _on_step(self, kin: Kinematics) -> None:
        rows, slots = self.fleet.rows(kin)
        if slots.size:
            self.channel.move(kin, rows, slots)
        self._step += 1
        if self._step % self.steps_per_update == 0 and slots.size:
            self._update(kin, rows, slots)

    def observe(self, kin: Kinematics, rows: np.ndarray, slots: np.ndarray) -> dict[str, np.ndarray]:
        """Step 1: what each learner senses and knows, its state index and its Eq. (1) reward."""
        speed = kin.speed_m_s[rows]
        gap = kin.leader_gap_m[rows]
        moving = speed > STANDSTILL_M_S
        headway = np.full(rows.size, np.inf)
        np.divide(gap, speed, out=headway, where=moving & np.isfinite(gap))
        lead_rows = kin.leader_row[rows]
        dv = np.where(lead_rows >= 0, kin.speed_m_s[lead_rows] - speed, np.nan)
        road = self.geometry.roads([kin.edge[i] for i in rows])
        x, y = kin.x_m[rows], kin.y_m[rows]
        ego_time = self.geometry.time_to_merge_s(x, y, speed)
        approaching = before_merge(road)
        merge_gap = np.full(rows.size, np.inf)
        known = np.zeros(rows.size, dtype=bool)
        if approaching.any():
            sel = np.flatnonzero(approaching)
            merge_gap[sel], known[sel] = merge_conflict_gap(self.geometry, self.knowledge, slots[sel], road[sel],
                                                            ego_time[sel], kin.time_ns, self.freshness_ns)
        self.totals.merge_gap_asked += int(approaching.sum())
        self.totals.merge_gap_known += int(known.sum())
        state = self.config.states.index(headway, speed, dv, merge_gap, known, approaching)
        reward = step_reward(self.config.reward_form, headway, speed, t_min_s=self.config.t_min_s,
                             desired_speed_m_s=self.max_speed_m_s)
        return {"speed": speed, "headway": headway, "road": road, "x": x, "y": y, "state": state,
                "reward": reward, "accel": kin.accel_m_s2[rows], "heading": kin.heading_deg[rows], "dv": dv,
                "merge_gap": merge_gap, "merge_known": known, "approaching": approaching}

    def _messages(self, now_ns: int, slots: np.ndarray, obs: dict[str, np.ndarray]) -> Frames:
        """Step 2: every learner's awareness message (with, for `qtable`, its Q-table's entries)."""
        rec = np.zeros(slots.size, MESSAGE)
        rec["sender_id"] = self.fleet.slot_node[slots]
        rec["timestamp_ns"] = now_ns + self.channel.send_offsets_ns(slots)
        for name, key in (("x_m", "x"), ("y_m", "y"), ("speed_m_s", "speed"), ("accel_m_s2", "accel"),
                          ("heading_deg", "heading"), ("headway_s", "headway"), ("reward", "reward")):
            rec[name] = obs[key]
        rec["learning_rate"] = self.learner.learning_rates(slots)
        rec["discount_factor"] = self.learner.discount_factors(slots)
        rec["road"] = obs["road"]
        if self.config.fedavg != "qtable":
            return Frames.own(rec)
        return Frames.own(rec, self.learner.shared(slots, self.config.qtable_max_entries))

    def _update(self, kin: Kinematics, rows: np.ndarray, slots: np.ndarray) -> None:
        now_ns = kin.time_ns
        self.inbox.deliver(self.channel.drain())
        obs = self.observe(kin, rows, slots)
        reward = obs["reward"]
        self.own_reward[slots] = reward
        self.channel.exchange(now_ns, slots, self._messages(now_ns, slots, obs))
        self.inbox.deliver(self.channel.drain())  # what a channel delivers at the send instant (the oracle)
        if self._updates % self.updates_per_decision == 0:  # in between, each learner holds its action
            self._decide(now_ns, slots, obs)
        self._updates += 1
        self.comm_metrics.tick(now_ns, slots, kin.xy_m[rows], self.knowledge, self.freshness_ns)
        self.totals.cumulative_reward += float(reward.sum())

    def _decide(self, now_ns: int, slots: np.ndarray, obs: dict[str, np.ndarray]) -> None:
        """Steps 4-5 at a decision: Q-update with the federated values (Algorithm 2), then the next action."""
        if self.config.credit != "chosen":
            self._credit_made(slots, obs["speed"])
        fed_reward, fed_alpha, fed_gamma = self.federation.federate(now_ns, slots, self.own_reward[slots],
                                                                    self.learner, self.knowledge,
                                                                    self.last_update_ns[slots])
        learned = self.prev_state[slots] >= 0
        if learned.any():
            s = slots[learned]
            self.totals.updates += self.learner.update(s, self.prev_state[s], self.prev_action[s], fed_reward[learned],
                                                       obs["state"][learned], terminal=False,
                                                       alpha=fed_alpha[learned], gamma=fed_gamma[learned])
        action = self.learner.act(slots, obs["state"], self.rng)
        self.accel[slots] = self.action_accel[action]
        self.prev_state[slots] = obs["state"]
        self.prev_action[slots] = action
        self.decided_speed[slots] = obs["speed"]
        self.last_update_ns[slots] = now_ns
        self.last_update = Update(now_ns, slots, obs, fed_reward, fed_alpha, fed_gamma, action)

    def _credit_made(self, slots: np.ndarray, speed_m_s: np.ndarray) -> None:
        """Credit `made`: each learner's last action becomes the one nearest the mean acceleration it made
        since its last decision (what the safety layer let through). Under `shielded` it stays the one chosen
        where the speed is what that action gives clipped to [0, top speed]: the floor and the top speed are
        no shield, and crediting "keep speed" for a decelerate at a standstill would leave that entry unlearnt."""
        learned = self.prev_state[slots] >= 0
        s = slots[learned]
        speed = speed_m_s[learned]
        made = (speed - self.decided_speed[s]) / self.decision_s
        nearest = np.abs(made[:, None] - self.action_accel[None, :]).argmin(axis=1)
        if self.config.credit == "shielded":
            chosen = self.prev_action[s]
            free = np.clip(self.decided_speed[s] + self.action_accel[chosen] * self.decision_s, 0.0, self.max_speed_m_s)
            nearest = np.where(np.abs(speed - free) <= UNCAPPED_TOLERANCE_M_S, chosen, nearest)
        self.prev_action[s] = nearest

    def command(self, slots: np.ndarray, accel_m_s2: np.ndarray, action: np.ndarray) -> None:
        """An outside policy (an RL environment's caller) replaces the actions just chosen for `slots`:
        the acceleration applied until the next update, and the action the Q-update will credit."""
        self.accel[slots] = accel_m_s2
        self.prev_action[slots] = action

    def message_age_ns(self, receiver: str, sender: str, now_ns: int) -> int | None:
        """Age of the latest message `receiver` holds from `sender` (None: never heard, or not learners)."""
        r, s = self.fleet.slot_of.get(receiver), self.fleet.slot_of.get(sender)
        if r is None or s is None or self.knowledge.timestamp_ns[r, s] == NEVER:
            return None
        return now_ns - int(self.knowledge.timestamp_ns[r, s])

    # --- results ----------------------------------------------------------------------------------

    def _safety_metrics(self) -> dict[str, object]:
        """How often the `informed` layer cut a learner's commanded speed (per learner and SUMO step)."""
        if self.safety is None:
            return {"safety_overrides": 0, "safety_override_share": 0.0}
        t = self.safety.totals
        return {"safety_overrides": t.overrides,
                "safety_override_share": t.overrides / t.commands if t.commands else 0.0}

    def metrics(self) -> dict[str, object]:
        """The learners' totals and the channel's own metrics, JSON-ready."""
        t = self.totals
        return {
            "learners": t.learners,
            "human_driven": t.human_driven,
            "q_updates": t.updates,
            "cumulative_reward": t.cumulative_reward,
            "collided_learners": t.collided_learners,
            "merge_gap_known_share": t.merge_gap_known / t.merge_gap_asked if t.merge_gap_asked else 0.0,
            **self._safety_metrics(),
            **self.comm_metrics.to_dict(),
            **self.channel.metrics(self.comm_metrics),
        }

