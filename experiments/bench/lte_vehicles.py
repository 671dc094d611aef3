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
from collections.abc import Callable, Generator, Sequence
from dataclasses import dataclass, field

import numpy as np
import simpy

from experiments.bench import MAX_BENCH_S, MAX_BYTES, MAX_REPEATS, MAX_UES, median_wall_s
from experiments.cli import ArgumentParser, number
from radios.config import MIN_TIME_S
from radios.lte import LteConfig, LteInterface, LteNetwork
from radios.relay import PullDelivery, RelayConfig, RelayServer, V2nRelay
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
    #: called when a vehicle joins with (relay protocol, its interface); e.g. to set `on_delivery` or outages
    on_join: Callable[[V2nRelay, LteInterface], None] | None = None


@dataclass
class VehicleRun:
    """A finished run: the relay protocol (with its records and `.lte`) and how many vehicles took part."""

    v2n: V2nRelay
    joined: int


def frame(node: int, step: int, size: int) -> bytes:
    """A frame that names its sender and step (so deliveries can be told apart), padded to `size`."""
    head = struct.pack("<qq", node, step)
    return head[:size] + bytes(max(0, size - len(head)))


class _Road:
    """The vehicles on the road: positions, speeds, ids, send offsets; they leave at the end and as many
    enter at the start, with new ids."""

    def __init__(self, load: VehicleLoad, v2n: V2nRelay, rng: np.random.Generator, step_ns: int) -> None:
        self.load, self.v2n, self.rng, self.step_ns = load, v2n, rng, step_ns
        lo, hi = load.speed_m_s
        self.x = rng.random(load.vehicles) * load.road_m
        self.y = rng.integers(0, load.lanes, load.vehicles) * 3.2
        self.speed = lo + (hi - lo) * rng.random(load.vehicles)
        self.node = np.arange(load.vehicles)
        self.offset = rng.integers(0, step_ns, load.vehicles)
        self.present: set[int] = set()
        self.joined = load.vehicles

    def join(self, ids: Sequence[int]) -> None:
        for n in ids:
            ue = self.v2n.lte.add_ue(n)
            self.present.add(n)
            if self.load.on_join is not None:
                self.load.on_join(self.v2n, ue)

    def advance(self) -> None:
        """One step on: the vehicles past the end leave (`remove_ue`), as many join at the start."""
        self.x = self.x + self.speed * (self.step_ns / 1e9)
        gone = np.flatnonzero(self.x >= self.load.road_m)
        for n in self.node[gone].tolist():
            self.v2n.lte.remove_ue(n)
            self.present.discard(n)
        self.node[gone] = self.joined + np.arange(gone.size)
        self.joined += gone.size
        self.x[gone] -= self.load.road_m
        self.offset[gone] = self.rng.integers(0, self.step_ns, gone.size)
        self.join(self.node[gone].tolist())

    def send(self, n: int, k: int) -> None:
        """Vehicle `n`'s push and pull of step `k`, if it is still on the road at its send time."""
        if n in self.present:
            ue = self.v2n.lte.ue(n)
            self.v2n.push(ue, frame(n, k, self.load.frame_bytes))
            self.v2n.pull(ue)


def _steps(env: simpy.Environment, road: _Road, inbox: list[PullDelivery], end_ns: int) -> Generator:
    """The kernel's order each step: leave and join, positions, the application's drain, the sends."""
    road.join(road.node.tolist())
    k = 0
    while env.now < end_ns:
        if k:
            road.advance()
        road.v2n.lte.set_positions(road.node, np.column_stack([road.x, road.y]))
        inbox.clear()  # the application's drain
        for n, off in zip(road.node.tolist(), road.offset.tolist(), strict=True):
            env.timeout(off).callbacks.append(lambda _e, n=n, k=k: road.send(n, k))
        k += 1
        yield env.timeout(road.step_ns)


def run_vehicles(load: VehicleLoad, seed: int,
                 setup: Callable[[simpy.Environment, V2nRelay], None] | None = None,
                 on_batch: Callable[[int, list[PullDelivery]], None] | None = None) -> VehicleRun:
    """Simulate `load` with root seed `seed`; `setup` may add outages or processes before the run,
    `on_batch(now_ns, deliveries)` sees every batch `on_deliveries` receives."""
    env = simpy.Environment()
    net_seed, road_seed = np.random.SeedSequence(seed).spawn(2)
    v2n = V2nRelay(LteNetwork(env, load.lte, net_seed), RelayServer(load.relay))
    inbox: list[PullDelivery] = []

    def received(got: list[PullDelivery]) -> None:
        inbox.extend(got)
        if on_batch is not None:
            on_batch(v2n.lte.now_ns, got)

    v2n.on_deliveries = received
    step_ns = load.interval_ms * NS_PER_MS
    end_ns = s_to_ns(load.sim_time_s)
    road = _Road(load, v2n, np.random.default_rng(road_seed), step_ns)
    if setup is not None:
        setup(env, v2n)
    env.process(_steps(env, road, inbox, end_ns))
    env.run(until=end_ns + s_to_ns(0.2))
    return VehicleRun(v2n, road.joined)


def outcome_lines(v2n: V2nRelay) -> list[str]:
    """Counts of push and pull outcomes and of delivered messages."""
    lines = []
    for name, table in (("push", v2n.push_table()), ("pull", v2n.pull_table())):
        labels, counts = np.unique(table["outcome"], return_counts=True)
        lines.append(f"  {name} outcomes: " + ", ".join(f"{a} {b}" for a, b in zip(labels, counts, strict=True)))
    lines.append(f"  messages delivered: {len(v2n.deliveries)}")
    return lines


#: Where a function's self time goes, by the first matching fragment of its file path (as `bench run`).
GROUPS = (
    ("LTE", ("radios/lte", "radios/relay", "radios/records", "radios/outages")),
    ("SimPy", ("simpy",)),
)


def run_and_read(load: VehicleLoad, seed: int) -> VehicleRun:
    """One run, then its push, pull and delivery tables (the timed unit of the benchmark)."""
    done = run_vehicles(load, seed)
    done.v2n.push_table()
    done.v2n.pull_table()
    done.v2n.delivery_table()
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
    print("\n".join(outcome_lines(last[0].v2n)))
    if args.profile:
        split = profile_split(load, int(args.seed))
        total = sum(split.values())
        print("profiled (cProfile self time): " + ", ".join(
            f"{name} {s:.2f} s ({100 * s / total:.0f}%)" for name, s in split.items()))
    return 0
