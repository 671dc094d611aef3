"""The co-simulation kernel: a SimPy clock in integer nanoseconds that steps SUMO.

`start()`, `advance(until_ns)` (as often as wanted) and `close()` drive a run step by step, as an
experiment or an environment wrapper does; `run()` is the three of them to the end.

One mobility process steps SUMO every `step_ns`; after each step it publishes the
vehicles' kinematics and calls the lifecycle hooks in a fixed order (departed, collided,
arrived, stepped), then applies the controller's accelerations for the next step. Radio
events happen between steps as other SimPy processes on the same environment.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import simpy

from cosim.controllers import Controller, SumoDriven
from cosim.kinematics import Kinematics
from cosim.sumo_bridge import CollisionEvent, StepResult, SumoBridge
from radios.config import check_positive
from radios.units import s_to_ns


@dataclass(frozen=True)
class KernelConfig:
    """Clock and SUMO settings of a run."""

    step_s: float = 0.1
    sim_time_s: float = 300.0
    leader_lookahead_m: float = 200.0

    def __post_init__(self) -> None:
        check_positive("step_s", self.step_s)
        check_positive("sim_time_s", self.sim_time_s)
        check_positive("leader_lookahead_m", self.leader_lookahead_m)

    @property
    def step_ns(self) -> int:
        return s_to_ns(self.step_s)

    @property
    def n_steps(self) -> int:
        """Whole SUMO steps in the run (sim_time_s rounded down to a step)."""
        return s_to_ns(self.sim_time_s) // self.step_ns


@dataclass
class Hooks:
    """Lifecycle callbacks, called in this order after every SUMO step."""

    departed: list[Callable[[Sequence[str], Kinematics], None]] = field(default_factory=list)
    collided: list[Callable[[Sequence[CollisionEvent]], None]] = field(default_factory=list)
    arrived: list[Callable[[Sequence[str], int], None]] = field(default_factory=list)
    stepped: list[Callable[[Kinematics], None]] = field(default_factory=list)


class Kernel:
    """SimPy environment + SUMO stepping process + hooks + controller."""

    def __init__(self, bridge: SumoBridge, config: KernelConfig, controller: Controller | None = None) -> None:
        self.bridge = bridge
        self.config = config
        self.controller: Controller = controller or SumoDriven()
        self.env = simpy.Environment(initial_time=0)
        self.hooks = Hooks()
        self.loaded: list[str] = []
        self.departed: list[str] = []
        self.arrived: list[str] = []
        self.collisions: list[CollisionEvent] = []
        self.kinematics: Kinematics | None = None
        self._driven: set[str] = set()
        self._mobility_process: simpy.Process | None = None
        self._undecided: Kinematics | None = None  # a step whose drive the controller deferred

    @property
    def now_ns(self) -> int:
        return self.env.now

    @property
    def end_ns(self) -> int:
        """The time of the run's last SUMO step."""
        return self.config.n_steps * self.config.step_ns

    @property
    def finished(self) -> bool:
        """True once the last SUMO step has been published."""
        return self._mobility_process is not None and self._mobility_process.processed

    def start(self) -> None:
        """Start SUMO and the stepping process. libsumo holds one simulation per process: starting a
        second kernel before the first is closed raises SumoError (run one process per simulation)."""
        self.bridge.start()
        self._mobility_process = self.env.process(self._mobility())

    @property
    def deciding(self) -> bool:
        """True while the controller has deferred its decision for the last step (see `advance`)."""
        return self._undecided is not None

    def advance(self, until_ns: int) -> None:
        """Process every event (SUMO steps, radio events) due at or before `until_ns` and the run's end.

        So the state at a time T is the same whether the run ends at T or goes on: a result read at T
        (`cosim.simulation.run_to`) is that of a run of length T.

        A controller may defer its decision (`accelerations` returns None, as an RL environment does to ask
        its caller): `advance` then returns right after that step's hooks, before any other event, and the
        next call first asks again, so a deferred decision changes nothing in the order of events.
        """
        if self._mobility_process is None:
            raise RuntimeError("advance() before start()")
        if self._undecided is not None and not self._drive(self._undecided):
            return
        until_ns = min(until_ns, self.end_ns)
        while self.env.peek() <= until_ns:
            self.env.step()
            if self._undecided is not None:
                return

    def close(self) -> None:
        """Close SUMO (idempotent); the kernel cannot be advanced afterwards."""
        self.bridge.close()

    def run(self) -> None:
        """Start SUMO, run all steps (and every radio event between them), close SUMO."""
        self.start()
        try:
            self.advance(self.end_ns)
        finally:
            self.close()

    def _mobility(self):
        step_ns = self.config.step_ns
        for _ in range(self.config.n_steps):
            yield self.env.timeout(step_ns)
            self._publish(self.bridge.step(self.env.now))

    def _publish(self, step: StepResult) -> None:
        kin = step.kinematics
        self.kinematics = kin
        self.loaded.extend(step.loaded)
        if step.departed:
            self.departed.extend(step.departed)
            self._adopt(step.departed)
            for hook in self.hooks.departed:
                hook(step.departed, kin)
        if step.collisions:
            self.collisions.extend(step.collisions)
            self._driven.difference_update(v for c in step.collisions for v in (c.collider, c.victim))
            for hook in self.hooks.collided:
                hook(step.collisions)
        if step.arrived:
            self.arrived.extend(step.arrived)
            self._driven.difference_update(step.arrived)
            for hook in self.hooks.arrived:
                hook(step.arrived, kin.time_ns)
        for hook in self.hooks.stepped:
            hook(kin)
        if self._driven:
            self._drive(kin)

    def _adopt(self, departed: Sequence[str]) -> None:
        adopted = self.controller.adopt(departed)
        if adopted:
            self.bridge.set_speed_mode(adopted, self.controller.speed_mode)
            self._driven.update(adopted)

    def _drive(self, kin: Kinematics) -> bool:
        """Apply the controller's accelerations; False (and the step kept for later) if it deferred them."""
        decision = self.controller.accelerations(kin)
        self._undecided = kin if decision is None else None
        if decision is None:
            return False
        rows, accel = decision
        if len(rows):
            speeds = np.maximum(kin.speed_m_s[rows] + np.asarray(accel) * self.config.step_s, 0.0)
            self.bridge.set_speeds([kin.ids[i] for i in rows], speeds.tolist())
        return True
