"""Regression check of the LTE model's results: `python -m experiments.bench lte_digest [options]`.

Runs a fixed set of seeded scenarios (the vehicle load of `lte_vehicles` and variants that reach every
branch: saturated links, discards, jitter-free coincident instants, pre-allocated access, proportional
fair, several cells with CQI tables and coverage gaps, HARQ losses, base-station and server outages,
delivery callbacks that push again) and prints one SHA-256 per scenario over its push, pull and
delivery tables and over the stream of delivery callbacks (`on_deliveries` batches and per-UE
`on_delivery` calls, with the instant of each). `--save FILE` writes the digests as JSON, `--check FILE`
compares with such a file and exits 1 on any difference: a speed change must leave them all equal.
The digests also depend on numpy's random streams, so compare files made with the same numpy.
"""

from __future__ import annotations

import hashlib
import json
import sys
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np
import simpy

from experiments.atomic import write_text_atomic
from experiments.bench.lte import run as run_static
from experiments.bench.lte_vehicles import VehicleLoad, frame, run_vehicles
from experiments.cli import ArgumentParser, UsageError, check_output
from radios.lte import LteConfig, LteInterface
from radios.relay import PullDelivery, RelayConfig, V2nRelay
from radios.units import s_to_ns


class Digest:
    """A SHA-256 over record tables and delivery callbacks, fed in a fixed order."""

    def __init__(self) -> None:
        self._h = hashlib.sha256()

    def _ints(self, *values: int) -> None:
        self._h.update(np.asarray(values, dtype=np.int64).tobytes())

    def batch(self, now_ns: int, deliveries: list[PullDelivery]) -> None:
        """An `on_deliveries` call."""
        self._h.update(b"B")
        self._ints(now_ns, len(deliveries))
        for d in deliveries:
            self.delivery(now_ns, d)

    def delivery(self, now_ns: int, d: PullDelivery) -> None:
        """A delivered pull response (an `on_delivery` call or one of a batch)."""
        self._h.update(b"D")
        self._ints(now_ns, d.receiver, d.pull_id, d.pull_ns, d.served_ns, d.delivered_ns, len(d.messages))
        for m in d.messages:
            self._ints(m.sender, m.push_ns, m.server_ns, len(m.payload))
            self._h.update(m.payload)

    def tables(self, v2n: V2nRelay) -> None:
        """The push, pull and delivery tables, column by column."""
        for name, table in (("push", v2n.push_table()), ("pull", v2n.pull_table()),
                            ("delivery", v2n.delivery_table())):
            self._h.update(f"T{name}".encode())
            for column, values in table.items():
                self._h.update(f"{column}:{values.dtype}:{values.shape}".encode())
                if values.dtype == object:
                    self._h.update("\0".join(values.tolist()).encode())
                else:
                    self._h.update(np.ascontiguousarray(values).tobytes())

    def hexdigest(self) -> str:
        return self._h.hexdigest()


def _at(env: simpy.Environment, t_ns: int, action: Callable[[], None]) -> None:
    env.timeout(t_ns - env.now).callbacks.append(lambda _e: action())


def _vehicles(load: VehicleLoad, seed: int = 7,
              setup: Callable[[simpy.Environment, V2nRelay], None] | None = None) -> str:
    digest = Digest()
    done = run_vehicles(load, seed, setup, on_batch=digest.batch)
    digest.tables(done.v2n)
    return digest.hexdigest()


def _echo(digest: Digest) -> Callable[[V2nRelay, LteInterface], None]:
    """Per-UE callbacks that are hashed and, for even nodes, push again from inside the callback."""
    def on_join(v2n: V2nRelay, ue: LteInterface) -> None:
        def got(d: PullDelivery) -> None:
            digest.delivery(v2n.lte.now_ns, d)
            if ue.node_id % 2 == 0 and len(d.messages) % 3 == 0:
                v2n.push(ue, frame(ue.node_id, -1, 60))
        v2n.on_delivery[ue] = got
    return on_join


def _faults(full: bool) -> str:
    digest = Digest()
    lte = LteConfig(sites_xy_m=((400.0, 0.0),), access="preallocated", ul_bler=0.3, dl_bler=0.3, max_retx=1,
                    backhaul_jitter="none", base_station_outages_s=((3.0, 3.3), (4.0, 4.1)))

    def setup(env: simpy.Environment, v2n: V2nRelay) -> None:
        _at(env, s_to_ns(5.0), lambda: v2n.server.add_outage(s_to_ns(6.0), s_to_ns(6.5)))
        _at(env, s_to_ns(8.0), lambda: v2n.lte.add_base_station_outage(s_to_ns(9.0), s_to_ns(9.2), site=0))
        _at(env, s_to_ns(10.0), lambda: v2n.server.add_outage(s_to_ns(10.0), s_to_ns(10.05)))

    load = VehicleLoad(vehicles=40, sim_time_s=20.0 if full else 12.0, frame_bytes=120, lte=lte,
                       on_join=_echo(digest))
    done = run_vehicles(load, 11, setup, on_batch=digest.batch)
    digest.tables(done.v2n)
    return digest.hexdigest()


def _cells(full: bool) -> str:
    lte = LteConfig(sites_xy_m=((300.0, 0.0), (1200.0, 0.0), (2100.0, 0.0)), cell_radius_m=420.0,
                    ul_cqi_by_distance=((150.0, 12), (300.0, 8), (420.0, 4)),
                    dl_cqi_by_distance=((150.0, 13), (300.0, 10), (420.0, 6)), backhaul_jitter="exponential")
    load = VehicleLoad(vehicles=60, sim_time_s=60.0 if full else 20.0, road_m=2400.0, frame_bytes=300, lte=lte,
                       relay=RelayConfig(tile_m=100.0, neighbour_rings=2, ttl_s=0.25))
    return _vehicles(load, 5)


def _static(full: bool) -> str:
    digest = Digest()
    digest.tables(run_static(300, 20.0 if full else 10.0, 10.0, 300, 1))
    return digest.hexdigest()


def scenarios(full: bool) -> dict[str, Callable[[], str]]:
    """The scenarios by name; `full` makes the long ones as long as the benchmarks."""
    base = VehicleLoad(sim_time_s=300.0 if full else 60.0)
    exact = replace(base.lte, backhaul_jitter="none")
    return {
        "vehicles": lambda: _vehicles(base),
        "vehicles-light": lambda: _vehicles(replace(base, vehicles=15, frame_bytes=350)),
        "jitter-none": lambda: _vehicles(replace(base, vehicles=30, sim_time_s=30.0, lte=exact)),
        "exact-preallocated": lambda: _vehicles(replace(
            base, vehicles=30, sim_time_s=30.0, lte=replace(exact, access="preallocated", ul_bler=0.0, dl_bler=0.0))),
        "pf-exponential": lambda: _vehicles(replace(base, vehicles=45, sim_time_s=30.0, lte=replace(
            base.lte, scheduler="proportional-fair", backhaul_jitter="exponential", discard_timer_ms=None,
            ul_cqi=5, dl_cqi=7))),
        "superseded": lambda: _vehicles(replace(base, vehicles=20, sim_time_s=20.0, interval_ms=20, lte=replace(
            base.lte, backhaul_jitter="exponential", backhaul_jitter_ms=15.0))),
        "pf-preallocated": lambda: _vehicles(replace(base, vehicles=25, sim_time_s=30.0, interval_ms=50, lte=replace(
            base.lte, scheduler="proportional-fair", access="preallocated", sr_period_ms=5, discard_timer_ms=50))),
        "cells": lambda: _cells(full),
        "faults": lambda: _faults(full),
        "bench-lte": lambda: _static(full),
    }


def read_digests(path: Path) -> dict[str, str]:
    """The digests of a file written by --save; UsageError naming the file if it cannot be read as one."""
    try:
        digests = json.loads(path.read_bytes().decode())["digests"]
    except OSError as exc:
        raise UsageError(f"argument --check: cannot read {path}: {exc.strerror or exc}") from None
    except (ValueError, KeyError, TypeError):
        digests = None
    if not isinstance(digests, dict) or not all(isinstance(v, str) for v in digests.values()):
        raise UsageError(f"argument --check: {path} is not a digest file (JSON with a 'digests' object)")
    return digests


def main(argv: Sequence[str] | None = None) -> int:
    parser = ArgumentParser(prog="python -m experiments.bench lte_digest", description=__doc__.splitlines()[0])
    parser.add_argument("--full", action="store_true", help="long scenarios (300 s vehicle load)")
    parser.add_argument("--only", action="append", default=None, help="run only this scenario (repeatable)")
    parser.add_argument("--save", type=Path, help="write the digests to this JSON file")
    parser.add_argument("--check", type=Path, help="compare with this JSON file; exit 1 on a difference")
    args = parser.parse_args(argv)
    table = scenarios(args.full)
    names = args.only or list(table)
    unknown = [n for n in names if n not in table]
    if unknown:
        parser.error(f"unknown scenario {unknown[0]!r}: expected one of {', '.join(table)}")
    expected = read_digests(args.check) if args.check else {}
    if args.save:
        check_output("--save", args.save)
    got: dict[str, str] = {}
    failed = 0
    for name in names:
        got[name] = table[name]()
        verdict = ""
        if args.check:
            want = expected.get(name)
            verdict = "  (not in the file)" if want is None else ("  same" if want == got[name] else "  DIFFERENT")
            failed += want is not None and want != got[name]
        print(f"{name:20s} {got[name]}{verdict}")
    if args.save:
        write_text_atomic(args.save, json.dumps({"numpy": np.__version__, "full": args.full, "digests": got}, indent=1)
                             + "\n")
    if failed:
        print(f"{failed} scenario(s) differ", file=sys.stderr)
        return 1
    return 0

