"""Assemble and run one co-simulation: scenario files, SUMO bridge, kernel; return its record."""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from cosim.controllers import Controller
from cosim.kernel import Kernel
from cosim.runconfig import RunConfig
from cosim.seeding import sumo_seed
from cosim.sumo_bridge import CollisionEvent, SumoBridge
from radios.units import ns_to_s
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

    @property
    def accidents(self) -> int:
        return len(self.collisions)

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall second."""
        return self.sim_time_s / self.wall_s if self.wall_s > 0 else float("inf")

    def summary(self) -> str:
        return (f"departed={self.departed} arrived={self.arrived} accidents={self.accidents} "
                f"wall={self.wall_s:.2f}s real_time_factor={self.real_time_factor:.0f}x")

    def to_record(self) -> dict[str, Any]:
        """The JSON record: full config, counts, every accident, timings."""
        return {
            "config": self.config.to_dict(),
            "loaded": self.loaded,
            "departed": self.departed,
            "arrived": self.arrived,
            "accidents": self.accidents,
            "collisions": [asdict(c) for c in self.collisions],
            "sim_time_s": self.sim_time_s,
            "wall_s": self.wall_s,
            "real_time_factor": self.real_time_factor,
        }


def make_kernel(config: RunConfig, controller: Controller | None = None, cache_dir: Path | None = None) -> Kernel:
    """Build the scenario files and a kernel (not yet started) for `config`."""
    files = build_merge(config.traffic, cache_dir)
    bridge = SumoBridge(files.net_file, files.route_file, step_ns=config.kernel.step_ns,
                        seed=sumo_seed(config.seed), min_gap_m=config.traffic.min_gap_m,
                        leader_lookahead_m=config.kernel.leader_lookahead_m)
    return Kernel(bridge, config.kernel, controller)


def run(config: RunConfig, controller: Controller | None = None, cache_dir: Path | None = None) -> RunResult:
    """Run `config` to its end and return the result."""
    kernel = make_kernel(config, controller, cache_dir)
    start = time.perf_counter()
    kernel.run()
    wall_s = time.perf_counter() - start
    return RunResult(config, len(kernel.loaded), len(kernel.departed), len(kernel.arrived),
                     tuple(kernel.collisions), ns_to_s(kernel.now_ns), wall_s)
