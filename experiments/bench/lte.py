"""Benchmark of the LTE V2N radio alone: `python -m experiments.bench lte [options]`.

UEs are dropped uniformly in one cell (default 300 in the 1000 m cell); each pushes a 300-byte
message and pulls at 10 Hz (both at the same instant of a random per-UE phase, as Algorithm 1 does)
for 60 s simulated. Prints the median wall time of several runs against the 10 s target, and from
the last run the uplink (push to server), vehicle-to-vehicle path (uplink + downlink, without the
wait for the next pull) and age-at-delivery latencies, the fractions delivered, the outcomes, and an
unloaded single-UE reference next to the analytic means.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import simpy

from experiments.bench import MAX_BENCH_S, MAX_BYTES, MAX_REPEATS, MAX_UES, median_wall_s
from experiments.cli import ArgumentParser, number
from radios.config import MIN_TIME_S
from radios.lte import LteConfig, LteNetwork, expected_downlink_ms, expected_uplink_ms
from radios.relay import RelayServer, V2nRelay
from radios.units import NS_PER_MS, s_to_ns

TARGET_WALL_S = 10.0


def run(n_ues: int, seconds: float, rate_hz: float, message_bytes: int, seed: int) -> V2nRelay:
    """Simulate the load and return the relay protocol with its records."""
    env = simpy.Environment()
    config = LteConfig()
    root = np.random.SeedSequence(seed)
    net_seed, drop_seed = root.spawn(2)
    net = LteNetwork(env, config, net_seed)
    v2n = V2nRelay(net, RelayServer())
    rng = np.random.default_rng(drop_seed)
    radius = config.cell_radius_m * np.sqrt(rng.random(n_ues))
    angle = rng.random(n_ues) * 2 * np.pi
    xy = np.column_stack([radius * np.cos(angle), radius * np.sin(angle)])
    ues = [net.add_ue(i) for i in range(n_ues)]
    net.set_positions(np.arange(n_ues), xy)
    period_ns = round(1e9 / rate_hz)
    phases = rng.integers(0, period_ns, n_ues).tolist()
    end_ns = s_to_ns(seconds)
    message = bytes(message_bytes)

    def vehicle(ue, phase_ns: int):
        yield env.timeout(phase_ns)
        while env.now < end_ns:
            v2n.push(ue, message)
            v2n.pull(ue)
            yield env.timeout(period_ns)

    for ue, phase in zip(ues, phases, strict=True):
        env.process(vehicle(ue, phase))
    env.run(until=end_ns + s_to_ns(0.2))
    return v2n


def _ms(values_ns: np.ndarray) -> str:
    if not values_ns.size:
        return "mean      - ms, p95      - ms"
    mean_ms, p95_ms = values_ns.mean() / NS_PER_MS, np.percentile(values_ns, 95) / NS_PER_MS
    return f"mean {mean_ms:6.2f} ms, p95 {p95_ms:6.2f} ms"


def report(v2n: V2nRelay) -> list[str]:
    """Latency and delivery lines of one finished run."""
    pushes, pulls, got = v2n.push_table(), v2n.pull_table(), v2n.delivery_table()
    ok = pushes["outcome"] == "delivered"
    answered = pulls["outcome"] == "delivered"
    lines = [
        f"  uplink (push -> server):        {_ms(pushes['uplink_ns'][ok])}",
        f"  vehicle to vehicle (up + down): {_ms(got['uplink_ns'] + got['downlink_ns'])}",
        f"  age at delivery (push -> rx):   {_ms(got['age_ns'])}",
        f"  pull round trip:                {_ms(pulls['round_trip_ns'][answered])}",
        f"  pushes delivered to server: {ok.mean():.4f} of {ok.size}; "
        f"pulls answered: {answered.mean():.4f} of {answered.size}; messages delivered: {got['age_ns'].size}",
    ]
    for name, table in (("push", pushes), ("pull", pulls)):
        labels, counts = np.unique(table["outcome"], return_counts=True)
        counted = ", ".join(f"{label} {n}" for label, n in zip(labels, counts, strict=True))
        lines.append(f"  {name} outcomes: {counted}")
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    parser = ArgumentParser(prog="python -m experiments.bench lte", description=__doc__.splitlines()[0])
    parser.add_argument("--ues", type=number(1, MAX_UES, integer=True), default=300, help="UEs in the cell (300)")
    parser.add_argument("--seconds", type=number(MIN_TIME_S, MAX_BENCH_S), default=60.0, help="simulated s (60)")
    parser.add_argument("--rate-hz", type=number(0, 1000, strict_low=True), default=10.0,
                        help="push and pull rate per UE (10)")
    parser.add_argument("--bytes", type=number(1, MAX_BYTES, integer=True), default=300, help="message size (300)")
    parser.add_argument("--repeats", type=number(1, MAX_REPEATS, integer=True), default=3, help="timed runs (3)")
    parser.add_argument("--seed", type=number(0, integer=True), default=1, help="root seed (1)")
    args = parser.parse_args(argv)
    last: list[V2nRelay] = []  # only the last run's records are kept for the report

    def once() -> None:
        last[:] = [run(args.ues, args.seconds, args.rate_hz, args.bytes, args.seed)]

    wall_s, samples = median_wall_s(once, args.repeats)
    verdict = "meets" if wall_s <= TARGET_WALL_S else "MISSES"
    print(f"LTE bench: {args.ues} UEs, {args.bytes} B push + pull at {args.rate_hz:g} Hz, {args.seconds:g} s")
    print(f"wall: median {wall_s:.2f} s of {args.repeats} ({', '.join(f'{s:.2f}' for s in samples)}) "
          f"-> {verdict} the {TARGET_WALL_S:g} s target")
    print("loaded:")
    print("\n".join(report(last[0])))
    config = LteConfig()
    print(f"light-load reference (20 UEs; analytic uplink {expected_uplink_ms(config):.2f} ms, "
          f"downlink {expected_downlink_ms(config):.2f} ms):")
    print("\n".join(report(run(20, args.seconds, args.rate_hz, args.bytes, args.seed))[:3]))
    return 0
