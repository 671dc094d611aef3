"""`python -m experiments.bench memory`: the peak memory of the study-default V2X run as simulated time grows.

Runs `python -m experiments.run --mode v2x` (the trained prior and the study's settings, seed 0) for each
of `--times` (default 300, 900 and 2,700 s, the paper's 45 minutes), each in its own subprocess, one after
the other, and prints each run's peak resident set size (the child's `ru_maxrss`, from `os.wait4`) and wall
time. Targets: the longest run <= 1 GB and <= 1.3x the shortest's peak, so that memory stays flat in
simulated time (a run's records are summarised as it goes) and every Fig. 7 worker fits on a laptop.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

from cosim.appconfig import MODES
from experiments.bench import MAX_BENCH_S
from experiments.cli import ArgumentParser, UsageError, number
from radios.config import check_choice

TARGET_PEAK_MB = 1024.0
TARGET_GROWTH = 1.3
DEFAULT_TIMES_S = (300.0, 900.0, 2700.0)


def times_s(text: str) -> tuple[float, ...]:
    """Comma-separated simulated times, s (each > 0 and at most a day), in increasing order."""
    parse = number(0, MAX_BENCH_S, strict_low=True)
    values = tuple(parse(part) for part in text.split(","))
    if list(values) != sorted(set(values)):
        raise argparse.ArgumentTypeError(f"{text!r} is not increasing")
    return values


def peak_rss_mb(sim_time_s: float, mode: str, seed: int, out_dir: Path) -> tuple[float, float]:
    """Peak RSS (MB) and wall time (s) of one run in a subprocess (its record written to `out_dir`)."""
    command = [sys.executable, "-m", "experiments.run", "--mode", mode, "--sim-time", f"{sim_time_s:g}",
               "--seed", str(seed), "--out", str(out_dir / f"{mode}_t{sim_time_s:g}.json")]
    start = time.perf_counter()
    child = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(child.pid, 0)
    wall_s = time.perf_counter() - start
    error = child.stderr.read().decode(errors="replace").strip() if child.stderr else ""
    if os.waitstatus_to_exitcode(status) != 0:
        raise UsageError(f"the {sim_time_s:g} s run failed: {error.splitlines()[-1] if error else status}")
    return usage.ru_maxrss / 1024.0, wall_s  # ru_maxrss is in KiB on Linux


def main(argv: Sequence[str] | None = None) -> int:
    p = ArgumentParser(prog="python -m experiments.bench memory", description=__doc__)
    p.add_argument("--times", type=times_s, default=DEFAULT_TIMES_S,
                   help="simulated times, s, comma-separated and increasing (default 300,900,2700)")
    p.add_argument("--mode", default="v2x", help="run mode (default v2x)")
    p.add_argument("--seed", type=number(0, integer=True), default=0, help="run seed (default 0)")
    args = p.parse_args(argv)
    check_choice("mode", args.mode, MODES)
    peaks = {}
    with tempfile.TemporaryDirectory() as out_dir:
        for sim_time_s in args.times:
            peak_mb, wall_s = peak_rss_mb(sim_time_s, args.mode, int(args.seed), Path(out_dir))
            peaks[sim_time_s] = peak_mb
            print(f"{args.mode} {sim_time_s:g} s: peak RSS {peak_mb:.0f} MB, wall {wall_s:.0f} s", flush=True)
    shortest, longest = min(peaks), max(peaks)
    growth = peaks[longest] / peaks[shortest]
    print(f"target: the {longest:g} s run <= {TARGET_PEAK_MB:.0f} MB: {peaks[longest]:.0f} MB "
          f"({'met' if peaks[longest] <= TARGET_PEAK_MB else 'missed'})")
    print(f"target: the {longest:g} s run <= {TARGET_GROWTH:g}x the {shortest:g} s run's: {growth:.2f}x "
          f"({'met' if growth <= TARGET_GROWTH else 'missed'})")
    print(f"load average: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    return 0
