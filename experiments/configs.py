"""The one builder of a run's configuration from a mode and the options the command lines offer.

`experiments.run` (and `train_env`), the sweeps' `RunSpec`, `experiments.train`'s episodes and the
benchmarks all call `build_config`; each keeps only its own policy (which options it offers, how it
names a prior, how it checks one). An option left at None keeps the mode's preset (`mode_preset`).
"""

from __future__ import annotations

import argparse
import math
from dataclasses import replace
from pathlib import Path
from typing import Any

from cosim.appconfig import CREDITS, RELAY_TO_SERVER, AppConfig, CommConfig, mode_preset
from cosim.kernel import KernelConfig
from cosim.runconfig import RunConfig
from cosim.safety import JUNCTION_MODELS, LAYER_CHOICES, PRECEDENCES, YIELD_POINTS, SafetyConfig
from experiments.cli import UsageError, number
from experiments.models import DEFAULT_FRESHNESS_S, DEFAULT_T_U_S, PRIORS, model_path, prior_app
from experiments.study import STUDY, intervals_s
from radios.config import MAX_TIME_S, ConfigError
from radios.units import s_to_ns
from scenarios.registry import DEFAULT_SCENARIO, make


def build_config(mode: str, *, flow_rate_veh_h: float = 1400.0, departure_speed_m_s: float = 7.5,
                 sim_time_s: float = 300.0, seed: int = 0, fedavg: str | None = None,
                 safety: SafetyConfig | None = None, reward_form: str = "capped", t_u_s: float = DEFAULT_T_U_S,
                 penetration: float | None = None, initial_q: float | None = None, prior: str | Path | None = None,
                 decision_s: float | None = None, credit: str = "chosen", freshness_s: float = DEFAULT_FRESHNESS_S,
                 comm_kind: str | None = None,
                 radio_scenario: str | None = None, relay_to_server: str | None = None,
                 shares: tuple[float, ...] | None = None, bs_outages_s: tuple[tuple[float, float], ...] = (),
                 server_outages_s: tuple[tuple[float, float], ...] = ()) -> RunConfig:
    """The RunConfig of `mode` on the default scenario with these options (ConfigError names a bad field).

    `relay_to_server`: what the relay server keeps of a relay's push (`cosim.appconfig.RELAY_TO_SERVER`;
    None: the default, "frame").

    `decision_s` and `credit`: the learners' decision timing (`cosim.appconfig.AppConfig`; None and "chosen"
    are Algorithm 1 as printed); `freshness_s`: how old a message the application still acts on.

    `prior`: None or "none" (an empty table), "trained" (`experiments.train`'s model of this mode and
    application), "trained-<safety layer>" (the same, trained behind that layer) or a model's path.
    Outages apply to the radios: a communication without any has none to take down, and they are left out.
    """
    traffic = make(DEFAULT_SCENARIO, flow_rate_veh_h=flow_rate_veh_h, departure_speed_m_s=departure_speed_m_s)
    comm, app = mode_preset(mode)
    comm = replace(comm, kind=comm_kind or comm.kind, scenario=radio_scenario or comm.scenario,
                   shares=shares if shares is not None else comm.shares,
                   relay_to_server=relay_to_server or comm.relay_to_server)
    if comm.kind == "radio" and (bs_outages_s or server_outages_s):
        comm = replace(comm, lte=replace(comm.lte, base_station_outages_s=tuple(bs_outages_s)),
                       relay_server=replace(comm.relay_server, outages_s=tuple(server_outages_s)))
    qlearning = app.qlearning if initial_q is None else replace(app.qlearning, initial_q=initial_q)
    app = replace(app, fedavg=fedavg or app.fedavg, safety=safety or SafetyConfig(), reward_form=reward_form,
                  t_u_s=t_u_s, penetration=app.penetration if penetration is None else penetration,
                  qlearning=qlearning, decision_s=decision_s, credit=credit, freshness_s=freshness_s)
    if prior is not None and prior != "none":
        model = (model_path(mode, prior_app(app, prior), relay_to_server=comm.relay_to_server) if prior in PRIORS
                 else Path(prior))
        app = replace(app, qlearning=replace(app.qlearning, prior_path=str(model)))
    return RunConfig(traffic=traffic, kernel=KernelConfig(sim_time_s=sim_time_s), seed=seed, app=app, comm=comm)


def layer_from_args(args: argparse.Namespace, **fields: Any) -> SafetyConfig:
    """The layer that `add_layer_options` (and `fields`: the mode, ...) describe; the yield point, the
    junction and the precedence are `informed`'s choices, so another layer keeps their defaults (and its plain
    label, `off`)."""
    layer = SafetyConfig(**{name: getattr(args, name) for name in LAYER_CHOICES}, **fields)
    return layer if layer.mode == "informed" else replace(layer, **{name: getattr(SafetyConfig, name)
                                                                    for name in LAYER_CHOICES})


def add_layer_options(p: argparse.ArgumentParser) -> None:
    """The `informed` layer's model choices (`cosim.safety.SafetyConfig`): --yield-at, --junction, --precedence."""
    p.add_argument("--yield-at", default=STUDY.yield_at, help=f"informed: where a vehicle waits for a foe "
                   f"due first that is not ahead of it: {', '.join(YIELD_POINTS)} (default {STUDY.yield_at}, the "
                   f"study's; {SafetyConfig.yield_at} without the layer's choices; cosim.safety)")
    p.add_argument("--junction", default=STUDY.junction, help=f"informed: where a vehicle stops counting as "
                   f"before the merge: {', '.join(JUNCTION_MODELS)} (default {STUDY.junction}, the study's; "
                   f"{SafetyConfig.junction} without the layer's choices; cosim.safety)")
    p.add_argument("--precedence", default=STUDY.precedence, help=f"informed: who goes first where the merge rule "
                   f"and the radar disagree on the junction: {', '.join(PRECEDENCES)} (default {STUDY.precedence}, "
                   f"the study's; radar: no vehicle waits for one that follows it on its radar, which ends the "
                   f"junction's deadlock; {SafetyConfig.precedence}: the merge rule's order by distance to the "
                   f"merge point, without the layer's choices; cosim.safety)")


def add_decision_options(p: argparse.ArgumentParser) -> None:
    """The learners' timing (`cosim.appconfig.AppConfig`): when they decide and which action an update credits,
    --decision and --credit, and how old a message they act on, --freshness."""
    p.add_argument("--decision", type=decision_interval, default=STUDY.decision_s, metavar="S|t_u",
                   help=f"the learners decide (update and choose) every S s, a multiple of t_u, while they observe and "
                   f"send every t_u (default {STUDY.decision_s:g}, the study's and Flow's RL step; t_u: every t_u, "
                   "Algorithm 1 as printed)")
    p.add_argument("--credit", default=STUDY.credit, help=f"which action a Q-update credits: {', '.join(CREDITS)} "
                   f"(default {STUDY.credit}, the study's; made: the one nearest the speed change the safety layer let "
                   f"through, post-posed shielding; shielded: made where the layer capped the speed, else the one "
                   f"chosen; {AppConfig.credit}: the one chosen, as Algorithm 1)")
    p.add_argument("--freshness", type=freshness_horizon, default=STUDY_FRESHNESS, metavar="S|Nt_u",
                   help=f"how old a message the application still acts on (safety layer, federation, relays): S s, "
                   f"or N update intervals (default {STUDY_FRESHNESS}, the study's: "
                   f"{STUDY.freshness_s(DEFAULT_T_U_S):g} s at the paper's t_u; {DEFAULT_FRESHNESS_S:g}: AppConfig's, "
                   "whatever t_u)")


def add_relay_option(p: argparse.ArgumentParser) -> None:
    """What the relay server keeps of a type-3 relay's push (`cosim.appconfig.RELAY_TO_SERVER`): --relay-to-server."""
    p.add_argument("--relay-to-server", default=STUDY.relay_to_server,
                   help=f"what the relay server keeps of a type-3 relay's push: {', '.join(RELAY_TO_SERVER)} (default "
                   f"{STUDY.relay_to_server}, the study's: each message it relays once, as its sender's; "
                   f"{CommConfig.relay_to_server}: the relay's frame whole, as the relay's)")


_DECISION_NUMBER = number(0, MAX_TIME_S, strict_low=True)
_SUMO_STEP = KernelConfig()


def update_interval(text: str) -> float:
    """An argparse type (--t-u): an update interval t_u in seconds, a positive multiple of the SUMO step."""
    accepted = f"a multiple of the {_SUMO_STEP.step_s:g} s SUMO step in (0, {MAX_TIME_S:g}] s"
    try:
        value = _DECISION_NUMBER(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"{text!r} is not {accepted}") from None
    if s_to_ns(value) == 0 or s_to_ns(value) % _SUMO_STEP.step_ns:
        raise argparse.ArgumentTypeError(f"{text!r} is not {accepted} (e.g. 0.1, 0.2, 1)")
    return value


update_interval.__name__ = "update interval"


def decision_interval(text: str) -> float | None:
    """An argparse type: a decision interval in seconds, or `t_u` (None: a decision every t_u)."""
    if text == "t_u":
        return None
    try:
        return _DECISION_NUMBER(text)
    except argparse.ArgumentTypeError as exc:
        raise argparse.ArgumentTypeError(f"{exc}, nor t_u") from None


decision_interval.__name__ = "decision interval"


STUDY_FRESHNESS = f"{STUDY.freshness_updates:g}t_u"


def horizon_s(freshness: str, t_u_s: float) -> float:
    """A freshness horizon in seconds from `S` (seconds) or `Nt_u` (N update intervals of `t_u_s`, to the
    nanosecond); ConfigError naming `freshness` for anything else."""
    text = freshness.strip()
    try:
        value = float(text.removesuffix("t_u")) if text else math.nan
    except ValueError:
        value = math.nan
    if not 0.0 < value <= MAX_TIME_S:
        raise ConfigError("freshness", freshness, f"a number of seconds in (0, {MAX_TIME_S:g}], or of update "
                          f"intervals (e.g. {STUDY_FRESHNESS})")
    return intervals_s(value, t_u_s) if text.endswith("t_u") else value


def freshness_horizon(text: str) -> str:
    """An argparse type: a freshness horizon `S` or `Nt_u` (`horizon_s`), kept as text until t_u is known."""
    try:
        horizon_s(text, DEFAULT_T_U_S)
    except ConfigError as exc:
        raise argparse.ArgumentTypeError(f"{text!r} is not {exc.accepted}") from None
    return text


freshness_horizon.__name__ = "freshness horizon"


def decision_from_args(args: argparse.Namespace, t_u_s: float) -> dict[str, Any]:
    """The `build_config` keywords that `add_decision_options` describe, at update interval `t_u_s`; UsageError
    naming --t-u and --decision if t_u does not divide the decision interval."""
    if args.decision is not None and s_to_ns(args.decision) % s_to_ns(t_u_s):
        raise UsageError(f"arguments --t-u and --decision: t_u {t_u_s:g} s does not divide the decision interval "
                         f"{args.decision:g} s: give a decision interval that t_u divides, or --decision t_u (a "
                         "decision every t_u)")
    return {"decision_s": args.decision, "credit": args.credit, "freshness_s": horizon_s(args.freshness, t_u_s)}
