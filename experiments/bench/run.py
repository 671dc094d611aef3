"""`python -m experiments.bench run`: a whole 300 s `--mode v2x` run at flow 1400, against bare SUMO.

Under the default `informed` safety layer the untrained fleet stands still and keeps ~50 learners on the
road (a V2X sweep run took ~110 s against ~22 s under `off`, the workload measured before the layer).

Prints the wall time of the run (median of `--repeats`; the whole call: start, run and metrics), its
ratio to the bare SUMO run of the kernel benchmark, and the split of the run's time between SUMO,
802.11p, LTE (with the relay server), the vehicles' application and the SimPy kernel, from a cProfile
of one more run (self time per function, grouped by the package it lives in). Targets: <= 10 s and <= 15x bare.
"""

from __future__ import annotations

import cProfile
import pstats
from collections.abc import Sequence
from dataclasses import replace

from cosim.appconfig import mode_preset
from cosim.kernel import KernelConfig
from cosim.runconfig import RunConfig
from cosim.safety import SAFETY_MODES, SafetyConfig
from cosim.simulation import run
from experiments.bench import MAX_REPEATS, median_wall_s
from experiments.bench.kernel import _bare_run
from experiments.cli import ArgumentParser, number
from radios.config import MAX_TIME_S, MIN_TIME_S
from scenarios.merge import MergeConfig

TARGET_WALL_S = 10.0
TARGET_RATIO = 15.0
#: Where a function's self time goes, by the first matching fragment of its file path.
GROUPS = (
    ("SUMO", ("libsumo", "sumo_bridge", "kinematics")),
    ("802.11p", ("radios/ieee80211p",)),
    ("LTE", ("radios/lte", "radios/relay", "radios/records", "radios/outages")),
    ("kernel (SimPy)", ("simpy", "cosim/kernel")),
    ("agents", ("cosim/",)),
)


def split(stats: pstats.Stats) -> dict[str, float]:
    """Self time per group (other: numpy and the standard library called from anywhere)."""
    totals = {name: 0.0 for name, _ in GROUPS} | {"other": 0.0}
    for (path, _, _), (_, _, self_time, _, _) in stats.stats.items():  # type: ignore[attr-defined]
        group = next((name for name, parts in GROUPS if any(p in path for p in parts)), "other")
        totals[group] += self_time
    return totals


def main(argv: Sequence[str] | None = None) -> int:
    p = ArgumentParser(prog="python -m experiments.bench run", description=__doc__)
    p.add_argument("--repeats", type=number(1, MAX_REPEATS, integer=True), default=3, help="runs (median)")
    p.add_argument("--sim-time", type=number(MIN_TIME_S, MAX_TIME_S), default=300.0, help="simulated s")
    p.add_argument("--mode", default="v2x", help="run mode (default v2x)")
    p.add_argument("--safety", default="informed", help=f"safety layer: {', '.join(SAFETY_MODES)} (default informed)")
    args = p.parse_args(argv)
    comm, app = mode_preset(args.mode)
    app = replace(app, safety=SafetyConfig(mode=args.safety))
    cfg = RunConfig(traffic=MergeConfig(flow_rate_veh_h=1400.0), kernel=KernelConfig(sim_time_s=args.sim_time),
                    comm=comm, app=app)
    bare, _ = median_wall_s(lambda: _bare_run(cfg), 3)
    # The whole call, as the bare run is timed: scenario and SUMO start, the run, and its metrics.
    wall, walls = median_wall_s(lambda: run(cfg), int(args.repeats))
    profiler = cProfile.Profile()
    profiler.enable()
    run(cfg)
    profiler.disable()
    shares = split(pstats.Stats(profiler))
    total = sum(shares.values())
    runs = ", ".join(f"{w:.2f}" for w in walls)
    print(f"{args.mode} run of {args.sim_time:g} s, safety {args.safety}: median wall {wall:.2f} s ({runs})"
          f"; bare SUMO {bare:.2f} s; ratio {wall / bare:.1f}x")
    print("split (cProfile self time): " + ", ".join(f"{k} {100 * v / total:.0f}%" for k, v in shares.items()))
    ok = wall <= TARGET_WALL_S and wall / bare <= TARGET_RATIO
    print(f"targets: <= {TARGET_WALL_S:g} s and <= {TARGET_RATIO:g}x bare: {'met' if ok else 'missed'}")
    return 0
