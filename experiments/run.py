"""`python -m experiments.run`: one run of the merge scenario, a one-line summary and a JSON record.

With `--bs-outage` or `--server-outage` (fault injection, repeatable), one more line per outage: the
connectivity and the merge-gap-known share before, during and after it (from the record's timeline).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from cosim.appconfig import COMM_KINDS, MODES, mode_preset
from cosim.fedavg import FEDAVG_MODES
from cosim.obu import RADIO_SCENARIOS
from cosim.reward import REWARD_FORMS
from cosim.runconfig import RunConfig
from cosim.safety import SAFETY_MODES, SafetyConfig
from cosim.simulation import run
from cosim.sumo_bridge import SumoError
from cosim.timeline import around
from experiments.cli import ArgumentParser, UsageError, check_intervals, check_output, interval, number, run_cli
from experiments.configs import (
    add_decision_options,
    add_layer_options,
    add_relay_option,
    build_config,
    decision_from_args,
    layer_from_args,
    update_interval,
)
from experiments.models import check_run_prior, decision_tag, freshness_tag, relay_tag
from experiments.records import provenance, write_record
from experiments.study import STUDY
from experiments.sweeps import outage_name
from radios.config import check_choice


def parser() -> ArgumentParser:
    p = ArgumentParser(prog="python -m experiments.run", description=__doc__)
    add_run_options(p)
    p.add_argument("--out", type=Path, default=None,
                   help="JSON record path (default results/runs/single/<run>.json)")
    return p


def add_run_options(p: ArgumentParser) -> None:
    """The options `config_from_args` reads (also those of `experiments.train_env`, which runs the same configs)."""
    p.add_argument("--flow-rate", type=number(0), default=1400.0, help="merge-lane inflow, veh/h (>= 0)")
    p.add_argument("--departure-speed", type=number(0, 20), default=7.5,
                   help="merge-lane departure speed, m/s (0 to 20, the vehicles' max speed)")
    p.add_argument("--sim-time", type=number(0, strict_low=True), default=300.0, help="simulated time, s (> 0)")
    p.add_argument("--seed", type=number(0, integer=True), default=0, help="run seed (integer >= 0)")
    p.add_argument("--mode", default="v2x", help=f"preset: {', '.join(MODES)} (default v2x)")
    p.add_argument("--comm", default=None, help=f"override the mode's communication: {', '.join(COMM_KINDS)}")
    p.add_argument("--scenario", default=None,
                   help=f"Table I radio scenario: {', '.join(RADIO_SCENARIOS)} (default: the mode's)")
    p.add_argument("--shares", default=None, help="with --scenario mixed: shares of types 1,2,3, e.g. 0.5,0.25,0.25")
    add_relay_option(p)
    p.add_argument("--fedavg", default=None, help=f"override the mode's federation: {', '.join(FEDAVG_MODES)}")
    p.add_argument("--penetration", type=number(0, 1), default=1.0, help="share of learning vehicles (0 to 1)")
    p.add_argument("--t-u", type=update_interval, default=0.1,
                   help="update interval t_u, s (a multiple of the 0.1 s SUMO step)")
    p.add_argument("--safety", default="informed",
                   help=f"safety layer: {', '.join(SAFETY_MODES)} (default informed; see cosim.safety)")
    p.add_argument("--emergency-decel", type=number(0, strict_low=True), default=SafetyConfig.emergency_decel_m_s2,
                   help="informed: the hardest braking, m/s^2 (> 0)")
    p.add_argument("--sensor-range", type=number(0, strict_low=True), default=SafetyConfig.sensor_range_m,
                   help="informed: the radar's range, m (> 0)")
    add_layer_options(p)
    add_decision_options(p)
    p.add_argument("--reward", default=STUDY.reward, help=f"reward form: {', '.join(REWARD_FORMS)} (default "
                   f"{STUDY.reward}, the study's, Flow's merge reward; capped: the paper's Eq. (1))")
    p.add_argument("--initial-q", type=number(-1e6, 1e6), default=0.0,
                   help="every entry of a fresh table without prior (> 0: optimistic; default 0)")
    p.add_argument("--prior", default="trained",
                   help="what every vehicle starts from (default %(default)s): trained (as in the sweeps: the "
                   "model of this mode, federation, safety layer and reward made by experiments.train), "
                   "trained-<safety> (that model trained behind another safety layer, e.g. trained-informed under "
                   "off), none (an empty table) or a model's .npz")
    p.add_argument("--bs-outage", type=interval, action="append", default=[], metavar="START:END",
                   help="every LTE base station down from START to END s (repeatable; needs radios)")
    p.add_argument("--server-outage", type=interval, action="append", default=[], metavar="START:END",
                   help="the relay server down from START to END s, restarting empty (repeatable; needs radios)")


#: The outage options and the config fields they set.
OUTAGE_OPTIONS = (("--bs-outage", "bs_outage", "bs"), ("--server-outage", "server_outage", "server"))


def default_out(cfg: RunConfig, mode: str) -> Path:
    t = cfg.traffic
    fedavg = cfg.app.fedavg if cfg.app else "none"
    variant = cfg.app.safety.mode if cfg.app else "sumo"  # and the reward and prior when not the defaults
    if cfg.app is not None and cfg.app.reward_form != "capped":
        variant += f"_{cfg.app.reward_form}"
    if cfg.app is not None and freshness_tag(cfg.app.freshness_s):
        variant += f"_{freshness_tag(cfg.app.freshness_s)}"
    if cfg.app is not None and decision_tag(cfg.app.decision_label):
        variant += f"_{cfg.app.decision_label}"
    if cfg.app is not None and cfg.app.qlearning.prior_path:
        variant += f"_prior-{Path(cfg.app.qlearning.prior_path).stem}"
    if relay_tag(cfg.comm.relay_to_server):
        variant += f"_{relay_tag(cfg.comm.relay_to_server)}"
    outages = outage_name(cfg.comm.lte.base_station_outages_s, cfg.comm.relay_server.outages_s)
    outages = "" if outages == "none" else f"_{outages}"
    name = (f"{mode}_{cfg.comm.kind}-{cfg.comm.scenario}_{fedavg}_{variant}_flow{t.flow_rate_veh_h:g}"
            f"_speed{t.departure_speed_m_s:g}_t{cfg.kernel.sim_time_s:g}_seed{cfg.seed}"
            f"{outages}.json")
    return Path("results") / "runs" / "single" / name


def _shares(text: str | None) -> tuple[float, ...] | None:
    if text is None:
        return None
    try:
        return tuple(float(v) for v in text.split(","))
    except ValueError:
        raise UsageError(f"argument --shares: {text!r} is not three comma-separated numbers") from None


def config_from_args(args: argparse.Namespace) -> RunConfig:
    """The RunConfig of the command line (ConfigError names any bad field)."""
    comm_kind = args.comm or mode_preset(args.mode)[0].kind
    check_choice("comm", comm_kind, COMM_KINDS)  # before the outages that need radios
    for option, name, _ in OUTAGE_OPTIONS:
        intervals = getattr(args, name)
        if intervals and comm_kind != "radio":
            raise UsageError(f"argument {option}: the {comm_kind!r} communication has no radios to take down "
                             f"(use --mode v2n or v2x, or --comm radio)")
        check_intervals(option, intervals, args.sim_time)
    safety = layer_from_args(args, mode=args.safety, emergency_decel_m_s2=args.emergency_decel,
                             sensor_range_m=args.sensor_range)
    cfg = build_config(args.mode, flow_rate_veh_h=args.flow_rate, departure_speed_m_s=args.departure_speed,
                       sim_time_s=args.sim_time, seed=int(args.seed), fedavg=args.fedavg, safety=safety,
                       reward_form=args.reward, t_u_s=args.t_u, penetration=args.penetration,
                       initial_q=args.initial_q, prior=args.prior, **decision_from_args(args, args.t_u),
                       comm_kind=args.comm, radio_scenario=args.scenario, relay_to_server=args.relay_to_server,
                       shares=_shares(args.shares),
                       bs_outages_s=tuple(args.bs_outage), server_outages_s=tuple(args.server_outage))
    check_run_prior(cfg, args.mode, args.prior)
    return cfg


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    cfg = config_from_args(args)
    out = args.out or default_out(cfg, args.mode)
    check_output("--out", out)  # before the run, not after it
    revision = provenance()  # of the code that runs, taken before it runs
    try:
        result = run(cfg)
    except SumoError as exc:
        raise UsageError(str(exc)) from exc
    write_record(out, {**result.to_record(), **revision})
    print(f"{result.summary()} record={out}")
    for _, name, label in OUTAGE_OPTIONS:
        for start, end in getattr(args, name):
            print(outage_line(result.timeline, label, start, end))
    return 0


def outage_line(timeline: dict, label: str, start_s: float, end_s: float) -> str:
    """How connectivity and the merge-gap-known share fared before, during and after one outage."""
    def three(column: str) -> str:
        return " / ".join("n/a" if v != v else f"{v:.2f}" for v in around(timeline, column, start_s, end_s))

    return (f"{label} outage {start_s:g}-{end_s:g} s, before / during / after: connectivity "
            f"{three('connectivity_any')} (cellular {three('connectivity_cellular')}), "
            f"merge gap known {three('merge_gap_known_share')}")


if __name__ == "__main__":
    sys.exit(run_cli("experiments.run", main))
