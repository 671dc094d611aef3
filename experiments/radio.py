"""`python -m experiments.radio`: the 802.11p channel alone (no SUMO), static nodes beaconing.

Layouts: `probe` (node 0 beacons alone, receivers every 5 m out to --max-distance) and `line` (--nodes
evenly spaced over --length metres, all beaconing). Prints to stdout a CSV of the packet delivery ratio
by distance bin (`bin_lo_m,expected,received,pdr`: sender-receiver pairs in range of a transmission,
pairs that decoded it, their ratio) and to stderr one line of run statistics.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence

import numpy as np
import simpy

from experiments.cli import ArgumentParser, UsageError, number, run_cli
from radios.config import MIN_TIME_S, ConfigError
from radios.ieee80211p import constants as k
from radios.ieee80211p.config import PATHLOSS_MODELS, ChannelConfig, Ieee80211pConfig, PhyConfig
from radios.ieee80211p.frames import Reason
from radios.ieee80211p.medium import Medium
from radios.units import s_to_ns

PROBE_SPACING_M = 5.0
#: The accepted ranges (docs/reproducibility.md lists them): a line of nodes, a day of beaconing, 100 km, a million bins
#: and a hundred million frames at most, so that no setting overflows the nanosecond clock or all but hangs.
MAX_NODES = 10_000
MAX_DISTANCE_M = 100_000.0
MAX_DURATION_S = 86_400.0
MAX_BINS = 1_000_000
MAX_FRAMES = 100_000_000
OPTION_OF = {"rate_mbps": "--rate", "tx_power_dbm": "--tx-power", "sensitivity_dbm": "--sensitivity",
             "noise_figure_db": "--noise-figure", "pathloss": "--pathloss", "exponent": "--exponent",
             "ref_loss_db": "--ref-loss", "nakagami_m": "--nakagami-m"}


def build_parser() -> ArgumentParser:
    p = ArgumentParser(prog="python -m experiments.radio", description=__doc__.splitlines()[0])
    p.add_argument("--layout", choices=("probe", "line"), default="line")
    p.add_argument("--nodes", type=number(1, MAX_NODES, integer=True), default=100, help="line: number of nodes")
    p.add_argument("--length", type=number(0, MAX_DISTANCE_M, strict_low=True), default=1000.0,
                   help="line: metres")
    p.add_argument("--duration", type=number(MIN_TIME_S, MAX_DURATION_S), default=10.0,
                   help="seconds of beaconing")
    p.add_argument("--interval", type=number(MIN_TIME_S, MAX_DURATION_S), default=0.1, help="beacon interval, s")
    p.add_argument("--payload", type=number(0, k.MAX_PAYLOAD_BYTES, integer=True), default=200, help="bytes")
    rates = ", ".join(f"{r:g}" for r in k.OFDM_RATES)
    p.add_argument("--rate", type=number(), default=6.0, help=f"Mbit/s: {rates}")
    p.add_argument("--tx-power", type=number(), default=k.TX_POWER_DBM, help="dBm")
    p.add_argument("--sensitivity", type=number(), default=k.SENSITIVITY_DBM, help="dBm")
    p.add_argument("--noise-figure", type=number(), default=k.NOISE_FIGURE_DB, help="dB")
    p.add_argument("--pathloss", choices=PATHLOSS_MODELS, default="logdistance")
    p.add_argument("--exponent", type=number(), default=2.0, help="log-distance exponent / free-space alpha")
    p.add_argument("--ref-loss", type=number(), default=k.LOG_DISTANCE_REF_LOSS_DB, help="dB at 1 m")
    p.add_argument("--nakagami-m", type=number(), default=0.0, help="Nakagami m (0: no fading)")
    p.add_argument("--bin", type=number(0, strict_low=True), default=25.0,
                   help=f"distance bin, m (at most {MAX_BINS:,} bins up to --max-distance)")
    p.add_argument("--max-distance", type=number(0, MAX_DISTANCE_M, strict_low=True), default=1500.0, help="m")
    p.add_argument("--seed", type=number(0, integer=True), default=1)
    return p


def radio_config(args) -> Ieee80211pConfig:
    """The radio settings of the command line; a bad value is reported under its option's name."""
    try:
        phy = PhyConfig(rate_mbps=args.rate, tx_power_dbm=args.tx_power, sensitivity_dbm=args.sensitivity,
                        noise_figure_db=args.noise_figure)
        channel = ChannelConfig(pathloss=args.pathloss, exponent=args.exponent, ref_loss_db=args.ref_loss,
                                nakagami_m=args.nakagami_m)
    except ConfigError as error:
        raise UsageError(f"argument {OPTION_OF[error.field]}: {error.value!r} is invalid: "
                         f"expected {error.accepted}") from None
    return Ieee80211pConfig(phy=phy, channel=channel)


def check_sizes(args) -> None:
    """The bins and frames the options ask for, bounded before anything is allocated or run."""
    if math.ceil(args.max_distance / args.bin) > MAX_BINS:
        raise UsageError(f"argument --bin: {args.bin:g} is invalid: expected a bin of at least --max-distance / "
                         f"{MAX_BINS:,} ({args.max_distance / MAX_BINS:g} m)")
    senders = 1 if args.layout == "probe" else args.nodes
    frames = senders * math.ceil(args.duration / args.interval)
    if frames > MAX_FRAMES:
        raise UsageError(f"argument --interval: {args.interval:g} is invalid: {frames:,} frames over --duration "
                         f"{args.duration:g} s; expected at most {MAX_FRAMES:,}")


def layout(args) -> tuple[np.ndarray, np.ndarray]:
    """(x positions in metres of nodes 0..n-1, the ids of the nodes that beacon)."""
    if args.layout == "probe":
        receivers = np.arange(1, math.floor(args.max_distance / PROBE_SPACING_M) + 1) * PROBE_SPACING_M
        return np.concatenate(([0.0], receivers)), np.array([0])
    xs = np.linspace(0.0, args.length, args.nodes) if args.nodes > 1 else np.zeros(1)
    return xs, np.arange(args.nodes)


def simulate(config: Ieee80211pConfig, xs: np.ndarray, senders: np.ndarray, duration_s: float,
             interval_s: float, payload_bytes: int, seed: int) -> Medium:
    """Static nodes on a line, each sender beaconing every interval from a random offset in the first
    one, for duration_s; runs until the last frame is decided."""
    radio_seed, traffic_seed = np.random.SeedSequence(seed).spawn(2)
    env = simpy.Environment()
    medium = Medium(env, radio_seed, config, initial_nodes=len(xs))
    radios = [medium.add_radio(i, (float(x), 0.0)) for i, x in enumerate(xs)]
    interval_ns, duration_ns = s_to_ns(interval_s), s_to_ns(duration_s)
    offsets = np.random.default_rng(traffic_seed).integers(0, interval_ns, len(senders))
    payload = bytes(payload_bytes)
    schedule = sorted(zip(offsets.tolist(), senders.tolist(), strict=True))

    def beacons():  # one process for all senders: every interval, each at its own offset
        for period_start in range(0, duration_ns, interval_ns):
            for offset, node in schedule:
                if period_start + offset >= duration_ns:
                    return
                yield env.timeout(period_start + offset - env.now)
                radios[node].send(payload)

    env.process(beacons())
    env.run()
    return medium


def pdr_by_distance(receptions: dict[str, np.ndarray], bin_m: float,
                    max_distance_m: float) -> list[tuple[float, int, int]]:
    """(bin start, pairs in range, pairs decoded) per distance bin up to max_distance_m."""
    n_bins = math.ceil(max_distance_m / bin_m)
    distance = receptions["distance_m"].astype(np.float64)
    near = distance <= max_distance_m
    index = np.minimum((distance[near] // bin_m).astype(np.int64), n_bins - 1)
    expected = np.bincount(index, minlength=n_bins)
    received = np.bincount(index, weights=receptions["reason"][near] == Reason.DECODED, minlength=n_bins)
    return [(i * bin_m, int(e), int(r)) for i, (e, r) in enumerate(zip(expected, received, strict=True))]


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    config = radio_config(args)
    check_sizes(args)
    xs, senders = layout(args)
    start = time.perf_counter()
    medium = simulate(config, xs, senders, args.duration, args.interval, args.payload, args.seed)
    wall_s = time.perf_counter() - start
    rows = pdr_by_distance(medium.records.receptions(), args.bin, args.max_distance)
    lines = ["bin_lo_m,expected,received,pdr"]
    lines += [f"{lo:g},{e},{r},{r / e:.6f}" if e else f"{lo:g},0,0,nan" for lo, e, r in rows]
    sys.stdout.write("\n".join(lines) + "\n")
    transmissions = medium.records.transmissions()["frame_id"].size
    receptions = medium.records.outcome_counts()["DECODED"]
    print(f"transmissions={transmissions} receptions={receptions} simulated_s={args.duration:g} "
          f"wall_s={wall_s:.3f} tx_per_wall_s={transmissions / wall_s:.0f}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(run_cli("experiments.radio", main))
