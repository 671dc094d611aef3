"""Benchmarks: `python -m experiments.bench NAME`; each NAME is a module here with a `main(argv)`."""

from __future__ import annotations

import argparse
import pkgutil
import statistics
import time
from collections.abc import Callable

from cosim.reward import REWARD_FORMS
from cosim.runconfig import RunConfig
from cosim.safety import SAFETY_MODES
from experiments.cli import number
from experiments.configs import (
    add_decision_options,
    add_layer_options,
    add_relay_option,
    build_config,
    decision_from_args,
    layer_from_args,
)
from experiments.models import DEFAULT_T_U_S, PRIORS, check_run_prior
from experiments.study import STUDY
from radios.config import MAX_TIME_S, MIN_TIME_S, check_choice

#: Upper bounds of the benchmarks' options (their lower bounds are in their parsers): a day simulated, ten
#: thousand UEs or vehicles, 1 MB messages, a thousand repeats.
MAX_BENCH_S = 86_400.0
MAX_UES = 10_000
MAX_BYTES = 1_000_000
MAX_REPEATS = 1_000


def names() -> list[str]:
    """The available benchmarks: every module of this package."""
    return sorted(m.name for m in pkgutil.iter_modules(__path__) if not m.name.startswith("_"))


def median_wall_s(fn: Callable[[], object], repeats: int) -> tuple[float, list[float]]:
    """Run `fn` `repeats` times; return the median wall time in seconds and all the samples."""
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - start)
    return statistics.median(samples), samples


def add_run_options(p: argparse.ArgumentParser) -> None:
    """The options of the benchmarks that time a whole run: repeats, simulated time, mode, safety layer (and its
    model choices), decision timing, reward, prior and what the relay server keeps of a relay's push."""
    p.add_argument("--repeats", type=number(1, MAX_REPEATS, integer=True), default=3, help="runs of each (median)")
    p.add_argument("--sim-time", type=number(MIN_TIME_S, MAX_TIME_S), default=300.0, help="simulated s")
    p.add_argument("--mode", default="v2x", help="run mode (default v2x)")
    p.add_argument("--safety", default="informed", help=f"safety layer: {', '.join(SAFETY_MODES)} (default informed)")
    add_layer_options(p)
    add_decision_options(p)
    p.add_argument("--reward", default=STUDY.reward, help=f"reward form: {', '.join(REWARD_FORMS)} (default "
                   f"{STUDY.reward}, the study's)")
    p.add_argument("--prior", default="trained",
                   help="trained (the default: the committed model of the mode, safety and reward, as the sweeps "
                        "run) or none (an empty table: the fleet barely moves behind `informed`)")
    add_relay_option(p)


def run_config(args: argparse.Namespace) -> RunConfig:
    """The benchmarked run: the mode's preset at 1400 veh/h with the chosen safety layer, reward and prior
    (a missing or mismatched model is a one-line error naming --prior)."""
    check_choice("prior", args.prior, PRIORS)
    config = build_config(args.mode, flow_rate_veh_h=1400.0, sim_time_s=args.sim_time,
                          safety=layer_from_args(args, mode=args.safety), reward_form=args.reward, prior=args.prior,
                          relay_to_server=args.relay_to_server, **decision_from_args(args, DEFAULT_T_U_S))
    check_run_prior(config, args.mode, args.prior)
    return config
