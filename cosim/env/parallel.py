"""The co-simulation as a PettingZoo ParallelEnv: the Table II merge, its learners as agents, one step per decision.

Built from the same RunConfig as `experiments.run` (`cosim.simulation.assemble`): SUMO, the radios,
relaying, Algorithm 1 and the safety layer run exactly as in a run; the caller only chooses, at every
decision (every t_u, or every `AppConfig.decision_s` while messages still go every t_u), the actions of the
learners it names (the others keep their own tabular choice, see
`cosim.env.control`). Agents are the learning vehicles by SUMO id: one appears at its first update
after departure and leaves on arrival (terminated, reward 0) or collision (terminated, the configured
collision reward); at the run's end the ones left are truncated. Rewards are each learner's own reward
of the decision (Eq. (1) in the configured form), as the run's `cumulative_reward` sums them (which, with a
decision interval, also sums the t_u in between). Steps with
no learner on the road are skipped (nothing is decided there). `possible_agents` is every vehicle the
Poisson flows could insert (`possible_vehicles`), so most of them never appear (PettingZoo's API test
warns that they are never terminated). libsumo holds one simulation per process, so one env per process:
run several in subprocesses (docs/env.md).
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from cosim.application import Update
from cosim.env.control import CallerControl
from cosim.env.observation import observation_space, observations
from cosim.knowledge import NEVER, Route
from cosim.runconfig import RunConfig
from cosim.simulation import RunResult, Simulation, assemble
from cosim.sumo_bridge import CollisionEvent
from radios.config import ConfigError
from radios.units import NS_PER_S
from scenarios.merge import HIGHWAY_FLOW, RAMP_FLOW

ACTION_TYPES = ("discrete", "box")
#: Departures per flow assumed possible in a run: the Poisson mean plus ten standard deviations (and 10).
POISSON_SIGMAS = 10.0


def possible_vehicles(config: RunConfig) -> list[str]:
    """SUMO ids (`<flow>.<n>`) of every vehicle the run's Poisson flows may insert, with a wide margin."""
    t = config.traffic
    ids = []
    for flow, rate_veh_h in ((HIGHWAY_FLOW, t.highway_flow_veh_h), (RAMP_FLOW, t.flow_rate_veh_h)):
        mean = rate_veh_h * config.kernel.sim_time_s / 3600.0
        ids += [f"{flow}.{n}" for n in range(math.ceil(mean + POISSON_SIGMAS * math.sqrt(mean) + 10))]
    return ids


def run_seed(seed: object) -> int:
    """`seed` as a run's seed: an integer >= 0 (as Gymnasium's `np_random` takes), never 1.9 read as 1."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(f"seed: {seed!r} is not an integer >= 0")
    return int(seed)


class MergeParallelEnv(ParallelEnv):
    """Parallel env over one run of `config`; `reset(seed=s)` starts run s (the next seed without one)."""

    metadata: ClassVar[dict[str, Any]] = {"name": "merge_v2x_v0", "render_modes": []}
    _open: ClassVar[MergeParallelEnv | None] = None  # libsumo: one simulation per process

    def __init__(self, config: RunConfig, *, action_type: str = "discrete", max_learners: int | None = None,
                 cache_dir: Path | None = None) -> None:
        if config.app is None:
            raise ConfigError("app", None, "an application config (the env's agents are its learners)")
        if action_type not in ACTION_TYPES:
            raise ConfigError("action_type", action_type, f"one of {', '.join(ACTION_TYPES)}")
        if max_learners is not None and (isinstance(max_learners, bool) or not isinstance(max_learners, int)
                                         or max_learners < 1):
            raise ConfigError("max_learners", max_learners, "None or an integer >= 1")
        if MergeParallelEnv._open is not None:
            raise RuntimeError("another MergeParallelEnv is open in this process and libsumo runs one simulation "
                               "per process: close() it first, or run one env per process")
        MergeParallelEnv._open = self
        self.config = config
        self.max_learners = max_learners
        self.cache_dir = cache_dir
        self.render_mode = None
        self.possible_agents = possible_vehicles(config)
        self._possible = frozenset(self.possible_agents)
        t = config.traffic
        speed_cap = max(t.speed_limit_m_s, t.max_speed_m_s)
        reward_high = math.inf if config.app.reward_form == "paper_max" else 1.0
        self._observation_space = observation_space(speed_cap, reward_high, len(self.possible_agents))
        self._accel = np.array([-t.max_decel_m_s2, 0.0, t.max_accel_m_s2])
        self._action_space = spaces.Discrete(3) if action_type == "discrete" else spaces.Box(
            np.float32(-t.max_decel_m_s2), np.float32(t.max_accel_m_s2), shape=(1,), dtype=np.float32)
        self.agents: list[str] = []
        self.simulation: Simulation | None = None
        self._control: CallerControl | None = None
        self._seed: int | None = None
        self._slot: dict[str, int] = {}  # agent -> learner slot at the pending update
        self._obs: dict[str, np.ndarray] = {}  # every agent's latest observation
        self._finished: dict[str, str] = {}  # agents gone since the last step -> "collision" / "arrival"
        self._counters: dict[str, int] = {}
        self._wall_s = 0.0

    def observation_space(self, agent: str) -> spaces.Box:
        """The same Box object for every agent (`cosim.env.observation.FEATURES`)."""
        return self._observation_space

    def action_space(self, agent: str) -> spaces.Space:
        """Discrete(3): decelerate, keep, accelerate at the vehicles' limits; or a Box of one acceleration."""
        return self._action_space

    # --- episode ----------------------------------------------------------------------------------

    def reset(self, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        """Restart SUMO, the radios and the learners on run `seed` and advance to the first update."""
        if MergeParallelEnv._open is not self:
            raise RuntimeError("reset() of a closed MergeParallelEnv")
        self._end_run()
        self._seed = (self.config.seed if self._seed is None else self._seed + 1) if seed is None else run_seed(seed)
        config = replace(self.config, seed=self._seed)
        self.simulation = assemble(config, cache_dir=self.cache_dir)
        kernel, app = self.simulation.kernel, self.simulation.app
        assert app is not None
        self._control = CallerControl(app, self.max_learners)
        kernel.controller = self._control
        kernel.hooks.collided.append(self._on_collided)
        kernel.hooks.arrived.append(self._on_arrived)
        self.agents, self._obs, self._finished, self._wall_s = [], {}, {}, 0.0
        self._counters = self._radio_counters()
        kernel.start()
        obs, _, _, _, infos = self._advance()
        return obs, infos

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        """Apply the actions of the agents named (the others keep the learner's own) until the next update."""
        if self._control is None or not self.agents:
            raise RuntimeError("step() with no agent live: reset() first")
        unknown = [a for a in actions if a not in self._slot]
        if unknown:
            raise ValueError(f"actions: {unknown[0]!r} is not a live agent (live: {len(self.agents)} agents)")
        names = list(actions)
        slots = np.array([self._slot[a] for a in names], dtype=np.int64)
        accel, action = self._commands(names, [actions[a] for a in names])
        self._control.decide(slots, accel, action)
        return self._advance()

    def close(self) -> None:
        """Close SUMO and free the process for another env (idempotent)."""
        self._end_run()
        if MergeParallelEnv._open is self:
            MergeParallelEnv._open = None

    @property
    def seed(self) -> int | None:
        """The seed of the current run (None before the first reset)."""
        return self._seed

    def result(self) -> RunResult:
        """The run's result so far, as `cosim.simulation.run` returns it (at the run's end: the same record)."""
        if self.simulation is None:
            raise RuntimeError("result() before reset()")
        return self.simulation.result(self._wall_s)

    # --- internals --------------------------------------------------------------------------------

    def _commands(self, names: list[str], values: list[Any]) -> tuple[np.ndarray, np.ndarray]:
        """Accelerations and the action index the learner's Q-update credits (nearest for a Box)."""
        if isinstance(self._action_space, spaces.Discrete):
            for name, value in zip(names, values, strict=True):  # (1.7 or "2" is no action, not action 1 or 2)
                if not self._action_space.contains(value) or isinstance(value, bool):
                    raise ValueError(f"actions: {value!r} for {name!r} is not an action: expected 0, 1 or 2 "
                                     "(integers: -max_decel, keep, +max_accel)")
            action = np.array([int(v) for v in values], dtype=np.int64)
            return self._accel[action], action
        accel = np.array([float(np.asarray(v).reshape(-1)[0]) for v in values], dtype=np.float64)
        low, high = float(self._action_space.low[0]), float(self._action_space.high[0])
        if not np.all((accel >= low) & (accel <= high)):
            raise ValueError(f"actions: accelerations must lie in [{low:g}, {high:g}] m/s^2")
        return accel, np.abs(accel[:, None] - self._accel[None, :]).argmin(axis=1)

    def _advance(self) -> tuple[dict, dict, dict, dict, dict]:
        """Run to the next update with learners on the road (or the run's end) and report the step."""
        assert self.simulation is not None and self._control is not None
        kernel = self.simulation.kernel
        start = time.perf_counter()
        kernel.advance(kernel.end_ns)
        self._wall_s += time.perf_counter() - start
        update = self._control.pending
        last = kernel.finished
        if update is not None and last:  # the run's last step: nothing the caller decides has an effect
            self._control.decide(np.empty(0, np.int64), np.empty(0), np.empty(0, np.int64))
            kernel.advance(kernel.end_ns)
        return self._report(update, last)

    def _report(self, update: Update | None, last: bool) -> tuple[dict, dict, dict, dict, dict]:
        assert self.simulation is not None
        app = self.simulation.app
        assert app is not None
        config = self.config.app
        assert config is not None
        obs, rewards, terminated, truncated, infos = {}, {}, {}, {}, {}
        radio = self._radio_step()
        now_s = self.simulation.kernel.now_ns / NS_PER_S
        for agent, cause in self._finished.items():
            obs[agent] = self._obs.pop(agent)
            rewards[agent] = config.collision_reward if cause == "collision" else 0.0
            terminated[agent], truncated[agent] = True, False
            infos[agent] = {"cause": cause, "time_s": now_s, "radio": radio}
        self._finished = {}
        ids: list[str] = []
        if update is not None:
            vehicle_of = {slot: v for v, slot in app.fleet.slot_of.items()}
            ids = [vehicle_of[s] for s in update.slots.tolist()]
            rows = observations(app, update, self._observation_space)
            ages = self._message_ages_s(update)
            for i, agent in enumerate(ids):
                obs[agent] = self._obs[agent] = rows[i]
                rewards[agent] = float(update.observation["reward"][i])
                terminated[agent], truncated[agent] = False, last
                infos[agent] = {"state": int(update.observation["state"][i]),
                                "learner_action": int(update.action[i]), "message_age_s": ages[i],
                                "time_s": now_s, "radio": radio}
        for agent in self.agents:  # live, but no update reached them before the run ended
            if agent not in obs:
                obs[agent], rewards[agent] = self._obs[agent], 0.0
                terminated[agent], truncated[agent] = False, True
                infos[agent] = {"time_s": now_s, "radio": radio}
        self.agents = [] if last else ids
        self._slot = {} if last else dict(zip(ids, update.slots.tolist(), strict=True)) if update else {}
        unknown = set(ids).difference(self._possible)
        if unknown:
            raise RuntimeError(f"vehicle {min(unknown)!r} is beyond possible_agents (raise POISSON_SIGMAS)")
        if last:
            self._end_run()
        return obs, rewards, terminated, truncated, infos

    def _message_ages_s(self, update: Update) -> np.ndarray:
        """Per agent, the age (s) of the newest message it holds from each agent of this update, in the order of
        `agents`; +inf for none held (an age of information that never started) and for its own entry."""
        assert self.simulation is not None and self.simulation.app is not None
        ts = self.simulation.app.knowledge.timestamp_ns[np.ix_(update.slots, update.slots)]
        ages = np.where(ts == NEVER, np.inf, (update.time_ns - ts) / NS_PER_S)
        np.fill_diagonal(ages, np.inf)
        return ages

    def _radio_counters(self) -> dict[str, int]:
        """The channel's running counts: messages sent per radio path, pairs handed to the learners per path."""
        assert self.simulation is not None and self.simulation.app is not None
        channel = self.simulation.app.channel
        sent = {f"sent_{k}": int(v) for k, v in getattr(channel, "sent", {}).items()}
        handed = getattr(channel, "handed_over", None)
        if handed is None:
            return sent
        return sent | {f"handed_over_{p.name.lower()}": int(handed[p]) for p in Route}

    def _radio_step(self) -> dict[str, int]:
        counters = self._radio_counters()
        step = {k: v - self._counters.get(k, 0) for k, v in counters.items()}
        self._counters = counters
        return step

    def _on_collided(self, events: list[CollisionEvent]) -> None:
        for event in events:
            for vehicle in (event.collider, event.victim):
                if vehicle in self._obs and vehicle not in self._finished:
                    self._finished[vehicle] = "collision"

    def _on_arrived(self, vehicle_ids: list[str], time_ns: int) -> None:
        for vehicle in vehicle_ids:
            if vehicle in self._obs and vehicle not in self._finished:
                self._finished[vehicle] = "arrival"

    def _end_run(self) -> None:
        if self.simulation is not None:
            self.simulation.kernel.close()
        self._control = None
