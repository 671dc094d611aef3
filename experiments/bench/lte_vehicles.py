"""LTE V2N under the vehicle co-simulation's load: `python -m experiments.bench lte_vehicles [options]`.

The radio alone, driven the way `cosim.radio_channel` drives it (the 802.11p package and the kernel
are not needed): `--vehicles` vehicles drive an `--road-m` road through one cell at its middle; every
`--interval-ms` step, in the kernel's order, the vehicles past the end leave (`remove_ue`) and as many
enter at the start (`add_ue`, new ids), every position is pushed (`set_positions`), the deliveries
collected by `on_deliveries` since the last step are drained, and each vehicle is given a timeout at
its own fixed offset within the step at which it pushes a `--bytes` frame and pulls. Prints the median
wall time of `--repeats` runs (each reading the three record tables at the end, as a co-simulation
run does for its metrics) and the outcome counts of the last; `--profile` adds the split of one
more run's time (cProfile self time) between LTE, SimPy and the rest (this driver, numpy, ...).
"""

from __future__ import annotations

import cProfile
import pstats
import struct
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import simpy

from experiments.bench import MAX_BENCH_S, MAX_BYTES, MAX_REPEATS, MAX_UES, median_wall_s
from experiments.cli import ArgumentParser, number
from radios.config import MIN_TIME_S
from radios.lte import LteConfig, LteInterface, LteNetwork, PullDelivery
from radios.relay import RelayConfig, RelayServer
from radios.units import NS_PER_MS, s_to_ns


@dataclass(frozen=True)
class VehicleLoad:
    """The workload: how many vehicles, how often they send, the road and the radio configs."""

    vehicles: int = 60
    interval_ms: int = 100
    sim_time_s: float = 300.0
    frame_bytes: int = 200
    road_m: float = 800.0
    lanes: int = 2
    speed_m_s: tuple[float, float] = (20.0, 30.0)
    lte: LteConfig = field(default_factory=lambda: LteConfig(sites_xy_m=((400.0, 0.0),)))
    relay: RelayConfig = field(default_factory=RelayConfig)
    #: called when a vehicle joins with (network, its interface); e.g. to set `on_delivery` or outages
    on_join: Callable[[LteNetwork, LteInterface], None] | None = None


@dataclass
class VehicleRun:
    """A finished run: the network (with its records) and how many vehicles took part."""

    net: LteNetwork
    joined: int


def frame(node: int, step: int, size: int) -> bytes:
    """A frame that names its sender and step (so deliveries can be told apart), padded to `size`."""
    head = struct.pack("<qq", node, step)
    return head[:size] + bytes(max(0, size - len(head)))


def run_vehicles(load: VehicleLoad, seed: int,
                 setup: Callable[[simpy.Environment, LteNetwork], None] | None = None,
                 on_batch: Callable[[int, list[PullDelivery]], None] | None = None) -> VehicleRun:
    """Simulate `load` with root seed `seed`; `setup` may add outages or processes before the run,
    `on_batch(now_ns, deliveries)` sees every batch `on_deliveries` receives."""
    env = simpy.Environment()
    net_seed, road_seed = np.random.SeedSequence(seed).spawn(2)
    net = LteNetwork(env, load.lte, RelayServer(load.relay), net_seed)
    rng = np.random.default_rng(road_seed)
    step_ns = load.interval_ms * NS_PER_MS
    end_ns = s_to_ns(load.sim_time_s)
    inbox: list[PullDelivery] = []

    def received(got: list[PullDelivery]) -> None:
        inbox.extend(got)
        if on_batch is not None:
            on_batch(env.now, got)

    net.on_deliveries = received
    lo, hi = load.speed_m_s
    x = rng.random(load.vehicles) * load.road_m
    y = rng.integers(0, load.lanes, load.vehicles) * 3.2
    speed = lo + (hi - lo) * rng.random(load.vehicles)
    node = np.arange(load.vehicles)
    offset = rng.integers(0, step_ns, load.vehicles)
    present: set[int] = set()
    joined = load.vehicles
    if setup is not None:
        setup(env, net)

    def join(ids: Sequence[int]) -> None:
        for n in ids:
            ue = net.add_ue(n)
            present.add(n)
            if load.on_join is not None:
                load.on_join(net, ue)

    def send(n: int, k: int) -> None:
        if n in present:  # still on the road at its send time
            ue = net.ue(n)
            ue.push(frame(n, k, load.frame_bytes))
            ue.pull()

    def steps():
        nonlocal x, joined
        join(node.tolist())
        k = 0
        while env.now < end_ns:
            if k:
                x = x + speed * (step_ns / 1e9)
                gone = np.flatnonzero(x >= load.road_m)
                for n in node[gone].tolist():
                    net.remove_ue(n)
                    present.discard(n)
                node[gone] = joined + np.arange(gone.size)
                joined += gone.size
                x[gone] -= load.road_m
                offset[gone] = rng.integers(0, step_ns, gone.size)
                join(node[gone].tolist())
            net.set_positions(node, np.column_stack([x, y]))
            inbox.clear()  # the application's drain
            for n, off in zip(node.tolist(), offset.tolist(), strict=True):
                env.timeout(off).callbacks.append(lambda _e, n=n, k=k: send(n, k))
            k += 1
            yield env.timeout(step_ns)

    env.process(steps())
    env.run(until=end_ns + s_to_ns(0.2))
    return VehicleRun(net, joined)


def outcome_lines(net: LteNetwork) -> list[str]:
    """Counts of push and pull outcomes and of delivered messages."""
    lines = []
    for name, table in (("push", net.push_table()), ("pull", net.pull_table())):
        labels, counts = np.unique(table["outcome"], return_counts=True)
        lines.append(f"  {name} outcomes: " + ", ".join(f"{a} {b}" for a, b in zip(labels, counts, strict=True)))
    lines.append(f"  messages delivered: {len(net.deliveries)}")
    return lines


#: Where a function's self time goes, by the first matching fragment of its file path (as `bench run`).
GROUPS = (
    ("LTE", ("radios/lte", "radios/relay", "radios/records", "radios/outages")),
    ("SimPy", ("simpy",)),
)


def run_and_read(load: VehicleLoad, seed: int) -> VehicleRun:
    """One run, then its push, pull and delivery tables (the timed unit of the benchmark)."""
    done = run_vehicles(load, seed)
    done.net.push_table()
    done.net.pull_table()
    done.net.delivery_table()
    return done


def profile_split(load: VehicleLoad, seed: int) -> dict[str, float]:
    """Self seconds per group (and "other") of one profiled run."""
    profiler = cProfile.Profile()
    profiler.enable()
    run_and_read(load, seed)
    profiler.disable()
    totals = {name: 0.0 for name, _ in GROUPS} | {"other": 0.0}
    for (path, _, _), (_, _, self_s, _, _) in pstats.Stats(profiler).stats.items():  # type: ignore[attr-defined]
        group = next((name for name, parts in GROUPS if any(p in path for p in parts)), "other")
        totals[group] += self_s
    return totals


def main(argv: Sequence[str] | None = None) -> int:
    parser = ArgumentParser(prog="python -m experiments.bench lte_vehicles", description=__doc__.splitlines()[0])
    parser.add_argument("--vehicles", type=number(1, MAX_UES, integer=True), default=60,
                        help="vehicles on the road (60)")
    parser.add_argument("--interval-ms", type=number(1, MAX_BENCH_S * 1000, integer=True), default=100,
                        help="send period (100)")
    parser.add_argument("--sim-time", type=number(MIN_TIME_S, MAX_BENCH_S), default=300.0, help="simulated s (300)")
    parser.add_argument("--bytes", type=number(16, MAX_BYTES, integer=True), default=200, help="frame size (200)")
    parser.add_argument("--repeats", type=number(1, MAX_REPEATS, integer=True), default=5, help="timed runs (5)")
    parser.add_argument("--seed", type=number(0, integer=True), default=1, help="root seed (1)")
    parser.add_argument("--profile", action="store_true", help="also print the profiled split of one run")
    args = parser.parse_args(argv)
    load = VehicleLoad(vehicles=int(args.vehicles), interval_ms=int(args.interval_ms), sim_time_s=args.sim_time,
                       frame_bytes=int(args.bytes))
    last: list[VehicleRun] = []

    def once() -> None:
        last[:] = [run_and_read(load, int(args.seed))]

    wall_s, samples = median_wall_s(once, int(args.repeats))
    print(f"LTE vehicle load: {load.vehicles} vehicles on {load.road_m:g} m, {load.frame_bytes} B push + pull "
          f"every {load.interval_ms} ms, {load.sim_time_s:g} s ({last[0].joined} joined)")
    print(f"wall: median {wall_s:.2f} s of {len(samples)} ({', '.join(f'{s:.2f}' for s in samples)})")
    print("\n".join(outcome_lines(last[0].net)))
    if args.profile:
        split = profile_split(load, int(args.seed))
        total = sum(split.values())
        print("profiled (cProfile self time): " + ", ".join(
            f"{name} {s:.2f} s ({100 * s / total:.0f}%)" for name, s in split.items()))
    return 0
