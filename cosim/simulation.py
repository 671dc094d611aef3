"""Assemble and run one co-simulation: scenario files, SUMO bridge, kernel, vehicles, radios."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

from cosim.appconfig import CommConfig
from cosim.application import FleetApplication
from cosim.channels import NoChannel, OracleChannel
from cosim.controllers import Controller
from cosim.kernel import Kernel
from cosim.machine import machine
from cosim.merge_gap import MergeGeometry, geometry_from_net
from cosim.road_log import AccidentCause, RoadLog, count_by_cause
from cosim.runconfig import RunConfig
from cosim.seeding import component_rng, sumo_seed
from cosim.sumo_bridge import CollisionEvent, SumoBridge
from cosim.timeline import Timeline
from radios.units import ns_to_s, s_to_ns
from scenarios.merge import build_merge


@dataclass(frozen=True)
class RunResult:
    """What one run produced."""

    config: RunConfig
    loaded: int
    departed: int
    arrived: int
    collisions: tuple[CollisionEvent, ...]
    sim_time_s: float
    wall_s: float
    metrics: dict[str, Any] = field(default_factory=dict)
    causes: tuple[AccidentCause, ...] = ()  # one per collision, in the same order
    mean_speed_m_s: float = float("nan")
    timeline: dict[str, list[Any]] = field(default_factory=dict)  # per second (cosim.timeline); {} without learners

    @property
    def accidents(self) -> int:
        return len(self.collisions)

    @property
    def accidents_per_1000_departed(self) -> float:
        """Accidents per 1,000 departed vehicles, so that a road that jams does not look safer."""
        return 1000.0 * self.accidents / self.departed if self.departed else 0.0

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall second."""
        return self.sim_time_s / self.wall_s if self.wall_s > 0 else float("inf")

    def summary(self) -> str:
        reward = self.metrics.get("cumulative_reward")
        reward_txt = "" if reward is None else f" cumulative_reward={reward:.1f}"
        return (f"departed={self.departed} arrived={self.arrived} accidents={self.accidents} "
                f"({self.accidents_per_1000_departed:.0f} per 1000 departed){reward_txt} "
                f"wall={self.wall_s:.2f}s real_time_factor={self.real_time_factor:.0f}x")

    def to_record(self) -> dict[str, Any]:
        """The JSON record: full config, counts, every accident, metrics, the timeline, timings, and the
        machine and libraries it ran on (`cosim.machine`)."""
        return {
            "config": self.config.to_dict(),
            "loaded": self.loaded,
            "departed": self.departed,
            "arrived": self.arrived,
            "accidents": self.accidents,
            "accidents_by_cause": count_by_cause(self.causes),
            "collisions": [{**asdict(c), **asdict(x)} for c, x in zip(self.collisions, self.causes, strict=True)],
            "traffic": {"insertion_backlog": self.loaded - self.departed, "mean_speed_m_s": self.mean_speed_m_s,
                        "accidents_per_1000_departed": self.accidents_per_1000_departed},
            "metrics": self.metrics,
            "timeline": self.timeline,
            "sim_time_s": self.sim_time_s,
            "wall_s": self.wall_s,
            "real_time_factor": self.real_time_factor,
            "platform": dict(machine()),
        }


def make_kernel(config: RunConfig, controller: Controller | None = None, cache_dir: Path | None = None) -> Kernel:
    """Build the scenario files and a kernel (not yet started) for `config`."""
    files = build_merge(config.traffic, cache_dir)
    bridge = SumoBridge(files.net_file, files.route_file, step_ns=config.kernel.step_ns,
                        seed=sumo_seed(config.seed), min_gap_m=config.traffic.min_gap_m,
                        leader_lookahead_m=config.kernel.leader_lookahead_m)
    return Kernel(bridge, config.kernel, controller)


def enb_at_merge(comm: CommConfig, geometry: MergeGeometry) -> CommConfig:
    """`comm` with its eNB where the scenario puts it: with `enb_site` "merge", one site at the merge point."""
    if comm.kind != "radio" or comm.enb_site != "merge":
        return comm
    return replace(comm, lte=replace(comm.lte, sites_xy_m=((geometry.merge_x_m, geometry.merge_y_m),)))


def make_channel(config: RunConfig, kernel: Kernel, geometry: MergeGeometry):
    """The channel of `config.comm`: none, oracle, or the modelled radios on the kernel's clock."""
    kind = config.comm.kind
    if kind == "none":
        return NoChannel()
    if kind == "oracle":
        return OracleChannel()
    from cosim.radio_channel import RadioChannel

    freshness_ns = s_to_ns(config.app.freshness_s) if config.app is not None else 0
    return RadioChannel(kernel.env, enb_at_merge(config.comm, geometry), config.seed, kernel.config.step_ns,
                        freshness_ns)


def make_application(config: RunConfig, kernel: Kernel) -> FleetApplication | None:
    """The learners of `config.app` on `kernel` (None: SUMO drives everyone)."""
    if config.app is None:
        return None
    geometry = geometry_from_net(kernel.bridge.net_file, internal_as_approach=config.app.safety.junction == "lanes")
    return FleetApplication(kernel, config.app, geometry, make_channel(config, kernel, geometry),
                            component_rng(config.seed, "agents"),
                            max_accel_m_s2=config.traffic.max_accel_m_s2,
                            max_decel_m_s2=config.traffic.max_decel_m_s2,
                            vehicle_length_m=config.traffic.vehicle_length_m, min_gap_m=config.traffic.min_gap_m,
                            max_speed_m_s=config.traffic.max_speed_m_s)


@dataclass
class Simulation:
    """One assembled run: its kernel, learners (None: SUMO drives everyone) and the logs its record is made of.

    `run` drives it to the end at once; an RL environment (`cosim.env`) drives the same assembly step by step.
    """

    config: RunConfig
    kernel: Kernel
    app: FleetApplication | None
    road: RoadLog
    timeline: Timeline | None

    def result(self, wall_s: float, save_model: Path | None = None) -> RunResult:
        """The run's result so far (at its end: the whole run), optionally saving the fleet's model file."""
        kernel, app = self.kernel, self.app
        metrics: dict[str, Any] = {}
        if app is not None:
            metrics = app.metrics()
            if save_model is not None:
                app.learner.save(save_model)
        return RunResult(self.config, len(kernel.loaded), len(kernel.departed), len(kernel.arrived),
                         tuple(kernel.collisions), ns_to_s(kernel.now_ns), wall_s, metrics, tuple(self.road.causes),
                         self.road.mean_speed_m_s, self.timeline.to_dict() if self.timeline is not None else {})


def assemble(config: RunConfig, controller: Controller | None = None, cache_dir: Path | None = None) -> Simulation:
    """Kernel (not yet started), learners, road log and timeline of `config` (recorded with its eNB site)."""
    kernel = make_kernel(config, controller, cache_dir)
    config = replace(config, comm=enb_at_merge(config.comm, geometry_from_net(kernel.bridge.net_file)))
    app = make_application(config, kernel)
    freshness_ns = s_to_ns(config.app.freshness_s) if config.app is not None else 0
    road = RoadLog(kernel, freshness_ns, app.message_age_ns if app is not None else None)
    timeline = Timeline(kernel, app) if app is not None else None
    return Simulation(config, kernel, app, road, timeline)


def run(config: RunConfig, controller: Controller | None = None, cache_dir: Path | None = None,
        save_model: Path | None = None) -> RunResult:
    """Run `config` to its end and return the result (optionally saving what the fleet learnt as a model file)."""
    simulation = assemble(config, controller, cache_dir)
    start = time.perf_counter()
    simulation.kernel.run()
    return simulation.result(time.perf_counter() - start, save_model)


def run_to(config: RunConfig, times_s: Sequence[float], controller: Controller | None = None,
           cache_dir: Path | None = None) -> list[RunResult]:
    """One run of `config` to the latest of `times_s` (its sim time), with its result at each of them, in
    time order: each is, bit for bit but for the wall time, the result of a run of that length (nothing up
    to a time depends on when the run ends, and reading a result changes nothing in the run)."""
    steps = [s_to_ns(t) / config.kernel.step_ns for t in times_s]
    if not times_s or max(times_s) != config.kernel.sim_time_s or any(not n.is_integer() or n < 1 for n in steps):
        raise ValueError(f"times_s must be whole SUMO steps, the latest the run's sim_time_s "
                         f"({config.kernel.sim_time_s:g}), got {list(times_s)}")
    simulation = assemble(config, controller, cache_dir)
    kernel = simulation.kernel
    start = time.perf_counter()
    results = []
    kernel.start()
    try:
        for t_s in sorted(times_s):
            kernel.advance(s_to_ns(t_s))
            result = simulation.result(time.perf_counter() - start)
            ran = result.config  # as assembled (e.g. with the eNB site it used)
            results.append(replace(result, config=replace(ran, kernel=replace(ran.kernel, sim_time_s=t_s))))
    finally:
        kernel.close()
    return results
