"""`python -m experiments.bench radio`: the 802.11p channel alone, line layout, against the issue's targets.

100 and 200 nodes evenly spaced over 1000 m, all beaconing 200-byte frames at 10 Hz for 20 s simulated,
log-distance path loss (exponent 2) with Nakagami m = 3 fading; prints the median wall time of several
runs for each, the per-frame cost, and whether the target (2 s and 6 s on the project's 2-core machine)
is met.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from experiments.bench import MAX_BENCH_S, MAX_REPEATS, median_wall_s
from experiments.cli import ArgumentParser, number
from experiments.radio import simulate
from radios.config import MIN_TIME_S
from radios.ieee80211p.config import ChannelConfig, Ieee80211pConfig
from radios.ieee80211p.medium import Medium

TARGETS_S = {100: 2.0, 200: 6.0}
LENGTH_M, INTERVAL_S, PAYLOAD_BYTES = 1000.0, 0.1, 200


def main(argv: Sequence[str] | None = None) -> int:
    p = ArgumentParser(prog="python -m experiments.bench radio", description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=number(1, MAX_REPEATS, integer=True), default=3, help="runs per size (median)")
    p.add_argument("--duration", type=number(MIN_TIME_S, MAX_BENCH_S), default=20.0, help="simulated seconds")
    args = p.parse_args(argv)
    config = Ieee80211pConfig(channel=ChannelConfig(exponent=2.0, nakagami_m=3.0))
    print(f"radio bench: line of {LENGTH_M:g} m, {1 / INTERVAL_S:g} Hz, {PAYLOAD_BYTES} B, "
          f"log-distance n=2 + Nakagami m=3, {args.duration:g} s simulated, median of {args.repeats}")
    for nodes, target_s in TARGETS_S.items():
        xs = np.linspace(0.0, LENGTH_M, nodes)
        last: list[Medium] = []

        def run(xs: np.ndarray = xs, last: list[Medium] = last) -> None:
            last[:] = [simulate(config, xs, np.arange(xs.size), args.duration, INTERVAL_S, PAYLOAD_BYTES, 1)]

        median_s, samples = median_wall_s(run, args.repeats)
        frames = last[0].records.transmissions()["frame_id"].size
        target_s *= args.duration / 20.0  # the targets are for 20 s simulated
        runs = " ".join(f"{s:.2f}" for s in samples)
        print(f"nodes={nodes} frames={frames} median_wall_s={median_s:.2f} target_s={target_s:g} "
              f"({'met' if median_s <= target_s else 'MISSED'}) us_per_frame={median_s / frames * 1e6:.0f} "
              f"runs_s={runs}")
    return 0
