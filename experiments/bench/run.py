"""`python -m experiments.bench run`: a whole 300 s `--mode v2x` run at flow 1400, against bare SUMO.

By default it times the sweeps' workload: the committed model's moving fleet (`--prior trained`) at the
study's settings (`experiments.study`). Under the `informed` layer the untrained fleet (`--prior none`)
barely moves and keeps ~50 learners on the road, which is not what a user runs.

Prints the wall time of the run (median of `--repeats`; the whole call: start, run and metrics), its
ratio to a bare SUMO run of the same scenario (the kernel benchmark's, median of 3) and the split of the
run's time between the vehicles' update, 802.11p, LTE (with the relay server), SUMO and the rest (SimPy,
start-up), from a cProfile of one more run: each function's self time goes to the part whose file it is
in, and the self time of numpy and the standard library to the parts that called them, in proportion to
the time spent in them from each caller. Target: <= 12x bare SUMO (from 54x at c5b6c66; moonshot 6x).
"""

from __future__ import annotations

import cProfile
import pstats
from collections.abc import Sequence

from cosim.simulation import run
from experiments.bench import add_run_options, median_wall_s, run_config
from experiments.bench.kernel import _bare_run
from experiments.cli import ArgumentParser

TARGET_RATIO = 12.0
OTHER = "other"
#: Where a function's self time goes, by the first matching fragment of its file path; functions of no
#: part (numpy, the standard library, built-ins) pass theirs on to their callers.
PARTS = (
    ("802.11p", ("radios/ieee80211p",)),
    ("LTE", ("radios/lte", "radios/relay", "radios/records", "radios/outages")),
    ("SUMO", ("libsumo", "sumo_bridge", "kinematics")),
    (OTHER, ("simpy", "cosim/kernel", "cosim/simulation", "scenarios/")),
    ("vehicles' update", ("cosim/",)),
)
SHOWN = ("vehicles' update", "802.11p", "LTE", "SUMO", OTHER)  # the split's order
Function = tuple[str, int, str]


def part_of(path: str) -> str | None:
    """The part a source file belongs to (None: a library that works for its callers)."""
    return next((name for name, fragments in PARTS if any(f in path for f in fragments)), None)


def split(stats: pstats.Stats) -> dict[str, float]:
    """Self time per part, the time of library functions counted to the parts that called them."""
    table = stats.stats  # type: ignore[attr-defined]
    shares: dict[Function, dict[str, float]] = {}

    def owners(function: Function) -> dict[str, float]:
        """Which parts a function's self time is for, as fractions."""
        if function in shares:
            return shares[function]
        part = part_of(function[0])
        callers = table[function][4] if function in table else {}
        by_caller = sum(timing[2] for timing in callers.values())
        if part is not None or not by_caller:
            shares[function] = {part or OTHER: 1.0}
            return shares[function]
        shares[function] = {OTHER: 1.0}  # while its callers are resolved (recursion)
        found: dict[str, float] = {}
        for caller, timing in callers.items():
            for owner, fraction in owners(caller).items():
                found[owner] = found.get(owner, 0.0) + fraction * timing[2] / by_caller
        shares[function] = found
        return found

    totals = dict.fromkeys(SHOWN, 0.0)
    for function, (_, _, self_time, _, _) in table.items():
        for owner, fraction in owners(function).items():
            totals[owner] += fraction * self_time
    return totals


def main(argv: Sequence[str] | None = None) -> int:
    p = ArgumentParser(prog="python -m experiments.bench run", description=__doc__)
    add_run_options(p)
    args = p.parse_args(argv)
    cfg = run_config(args)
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
    print(f"{args.mode} run of {args.sim_time:g} s, safety {cfg.app.safety.label}, decisions {cfg.app.decision_label}, "
          f"reward {args.reward}, prior {args.prior}, relay to server {cfg.comm.relay_to_server}: "
          f"median wall {wall:.2f} s ({runs})"
          f"; bare SUMO {bare:.2f} s; ratio {wall / bare:.1f}x")
    print("split (cProfile): " + ", ".join(f"{k} {100 * v / total:.0f}%" for k, v in shares.items()))
    print(f"target: <= {TARGET_RATIO:g}x bare SUMO: {'met' if wall / bare <= TARGET_RATIO else 'missed'}")
    return 0
