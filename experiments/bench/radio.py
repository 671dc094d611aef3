"""`python -m experiments.bench radio`: the 802.11p channel alone on the line layout, and beside ns-3.

100 and 200 nodes evenly spaced over 1000 m, all beaconing 200-byte frames at 10 Hz for 20 s simulated,
log-distance path loss (exponent 2) with Nakagami m = 3 fading (the ns-3 reference workload). Prints, per
size, the median wall time of several runs, the cost per frame and per reception (a frame at a node within its
interference range, which senses it); then the cost per reception at 200 nodes over that at 100 (target <= 1.25x:
nothing superlinear in the nodes; at 200 nodes there are 4x the receptions). With an ns-3 reference program
(`--ns3 PATH`, or the environment variable NS3_REF80211P), each size is also run there, as
`PATH --nodes=N --duration=S`, and timed the same way, in turn with ours so that the machine's load hits both
alike; ours must be >= 25x faster at 100 nodes.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from experiments.bench import MAX_BENCH_S, MAX_REPEATS, median_wall_s
from experiments.cli import ArgumentParser, UsageError, number
from experiments.radio import simulate
from radios.config import MIN_TIME_S
from radios.ieee80211p.config import ChannelConfig, Ieee80211pConfig
from radios.ieee80211p.medium import Medium

SIZES = (100, 200)
LENGTH_M, INTERVAL_S, PAYLOAD_BYTES = 1000.0, 0.1, 200
TARGET_GROWTH = 1.25  # cost per reception at 200 nodes over that at 100
TARGET_VS_NS3 = 25.0  # ns-3 wall time over ours, at 100 nodes
NS3_VARIABLE = "NS3_REF80211P"


def ns3_wall_s(program: Path, nodes: int, duration_s: float) -> float:
    """Wall time of one run of the ns-3 reference program; UsageError naming it if it cannot run."""
    command = [str(program), f"--nodes={nodes}", f"--duration={duration_s:g}"]
    start = time.perf_counter()
    try:
        done = subprocess.run(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, check=False)
    except OSError as exc:
        raise UsageError(f"argument --ns3: cannot run {program}: {exc.strerror or exc}") from None
    wall_s = time.perf_counter() - start
    if done.returncode != 0:
        last = (done.stderr.decode(errors="replace").strip().splitlines() or [""])[-1]
        raise UsageError(f"argument --ns3: {' '.join(command)} exited with status {done.returncode}: {last}")
    return wall_s


def main(argv: Sequence[str] | None = None) -> int:
    p = ArgumentParser(prog="python -m experiments.bench radio", description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=number(1, MAX_REPEATS, integer=True), default=3, help="runs per size (median)")
    p.add_argument("--duration", type=number(MIN_TIME_S, MAX_BENCH_S), default=20.0, help="simulated seconds")
    p.add_argument("--ns3", type=Path, default=os.environ.get(NS3_VARIABLE) or None,
                   help=f"ns-3 reference program to time beside ours (default: ${NS3_VARIABLE}, if set)")
    args = p.parse_args(argv)
    config = Ieee80211pConfig(channel=ChannelConfig(exponent=2.0, nakagami_m=3.0))
    print(f"radio bench: line of {LENGTH_M:g} m, {1 / INTERVAL_S:g} Hz, {PAYLOAD_BYTES} B, "
          f"log-distance n=2 + Nakagami m=3, {args.duration:g} s simulated, median of {args.repeats}")
    wall: dict[int, float] = {}
    per_reception: dict[int, float] = {}
    ns3: dict[int, float] = {}
    for nodes in SIZES:
        xs = np.linspace(0.0, LENGTH_M, nodes)
        last: list[Medium] = []

        def run(xs: np.ndarray = xs, last: list[Medium] = last) -> None:
            last[:] = [simulate(config, xs, np.arange(xs.size), args.duration, INTERVAL_S, PAYLOAD_BYTES, 1)]

        samples, ns3_samples = [], []
        for _ in range(int(args.repeats)):  # in turn with ns-3, if given
            samples.append(median_wall_s(run, 1)[0])
            if args.ns3 is not None:
                ns3_samples.append(ns3_wall_s(args.ns3, nodes, args.duration))
        median_s = wall[nodes] = statistics.median(samples)
        frames = last[0].records.transmissions()["frame_id"].size
        receptions = sum(last[0].records.outcome_counts().values())
        per_reception[nodes] = median_s / receptions
        line = (f"nodes={nodes} frames={frames} receptions={receptions} median_wall_s={median_s:.2f} "
                f"us_per_frame={median_s / frames * 1e6:.0f} us_per_reception={per_reception[nodes] * 1e6:.2f} "
                f"runs_s={' '.join(f'{s:.2f}' for s in samples)}")
        if ns3_samples:
            ns3[nodes] = statistics.median(ns3_samples)
            line += f" ns3_wall_s={ns3[nodes]:.2f} ns3_over_ours={ns3[nodes] / median_s:.1f}"
        print(line)
    growth = per_reception[200] / per_reception[100]
    print(f"cost per reception 200/100 nodes = {growth:.2f}x, wall {wall[200] / wall[100]:.2f}x "
          f"(target <= {TARGET_GROWTH:g}x: "
          f"{'met' if growth <= TARGET_GROWTH else 'missed'})")
    if ns3:
        ratio = ns3[100] / wall[100]
        print(f"ns-3 / ours at 100 nodes = {ratio:.1f}x (target >= {TARGET_VS_NS3:g}x: "
              f"{'met' if ratio >= TARGET_VS_NS3 else 'missed'})")
    else:
        print(f"ns-3: not run (give --ns3 PATH or set {NS3_VARIABLE})")
    return 0
