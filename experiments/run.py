"""`python -m experiments.run`: one run of the merge scenario, a one-line summary and a JSON record."""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

from cosim.kernel import KernelConfig
from cosim.runconfig import RunConfig
from cosim.simulation import run
from cosim.sumo_bridge import SumoError
from experiments.cli import ArgumentParser, UsageError, number, run_cli
from experiments.records import provenance, write_json_atomic
from scenarios.registry import DEFAULT_SCENARIO, make


def parser() -> ArgumentParser:
    p = ArgumentParser(prog="python -m experiments.run", description=__doc__)
    p.add_argument("--flow-rate", type=number(0), default=1400.0, help="merge-lane inflow, veh/h (>= 0)")
    p.add_argument("--departure-speed", type=number(0, 20), default=7.5,
                   help="merge-lane departure speed, m/s (0 to 20, the vehicles' max speed)")
    p.add_argument("--sim-time", type=number(0, strict_low=True), default=300.0, help="simulated time, s (> 0)")
    p.add_argument("--seed", type=number(0, integer=True), default=0, help="run seed (integer >= 0)")
    p.add_argument("--out", type=Path, default=None,
                   help="JSON record path (default results/runs/single/<run>.json)")
    return p


def default_out(cfg: RunConfig) -> Path:
    t = cfg.traffic
    name = (f"flow{t.flow_rate_veh_h:g}_speed{t.departure_speed_m_s:g}_t{cfg.kernel.sim_time_s:g}"
            f"_seed{cfg.seed}.json")
    return Path("results") / "runs" / "single" / name


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    traffic = make(DEFAULT_SCENARIO, flow_rate_veh_h=args.flow_rate, departure_speed_m_s=args.departure_speed)
    cfg = RunConfig(traffic=traffic, kernel=KernelConfig(sim_time_s=args.sim_time), seed=int(args.seed))
    try:
        result = run(cfg)
    except SumoError as exc:
        raise UsageError(str(exc)) from exc
    out = args.out or default_out(cfg)
    write_json_atomic(out, {**result.to_record(), **provenance()})
    print(f"{result.summary()} record={out}")
    return 0


if __name__ == "__main__":
    sys.exit(run_cli("experiments.run", main))
