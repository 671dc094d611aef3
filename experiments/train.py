"""`python -m experiments.train --mode M --episodes K --episode-time S`: Algorithm 1's getTrainedModel.

Trains one Q-table per mode, federation and safety layer over K episodes of S simulated seconds on the
Table II merge, with the mode's own information in the state. Every vehicle of an episode starts from
the model so far and learns online as in a run; at the end of the episode the fleet's tables are pooled
(visit-weighted over every vehicle of the episode) into the next model: the fleet's experience is
shared between episodes, as Flow trains one policy for all its RL vehicles. `--pooling cumulative`
makes the model the visit-weighted average of every episode's pooled table so far (the
sample average of Sutton and Barto, 2nd ed., 2.4: each episode moves an entry by its share of all
visits, so the model settles instead of following the last episode's traffic); `last` (the default)
keeps the last episode's table alone. The defaults are the study's (`experiments.study`): learners that
decide every 1 s and credit the action the safety layer let through (`--decision t_u --credit chosen` is
Algorithm 1 as printed; `cosim.appconfig.AppConfig`), behind `informed` with `--yield-at stop_line
--junction lanes`, Flow's merge reward, tables starting at 10 (`--initial-q`).
Messages count for 10 update intervals (`--freshness`, the study's), 1 s at the paper's t_u.
Writes `<out>/models/<mode>_<fedavg>_<safety>_<reward>[_tu<t_u>][_fresh<S>s][_<decision>][_relay-<setting>].npz`
with a JSON sidecar (digest, state space, settings, curve) and
`<out>/train_<safety>[_tu<t_u>][_fresh<S>s][_<decision>].png`, the learning curves of every model of that safety
layer, t_u, freshness horizon and decision timing. `--seeds 0,1,2,3` trains
one model per training seed (each its own episodes' traffic), kept under `<out>/models/seeds/` and reused
when asked again with the same settings, and pools them,
visit-weighted, into the model (the same sample average over all their episodes); its curve is the mean
over the seeds, drawn with its 95 % confidence interval. A model (or a seed's) already there, whole and
trained with the same settings, is reused rather than trained again.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import zlib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from cosim.appconfig import MODES, AppConfig
from cosim.fedavg import FEDAVG_MODES
from cosim.learners import learner_kind
from cosim.reward import REWARD_FORMS
from cosim.runconfig import RunConfig
from cosim.safety import SAFETY_MODES
from cosim.simulation import run
from experiments.atomic import atomic_file
from experiments.cli import ArgumentParser, UsageError, check_output, number, run_cli
from experiments.configs import (
    add_decision_options,
    add_layer_options,
    add_relay_option,
    build_config,
    decision_from_args,
    layer_from_args,
    update_interval,
)
from experiments.models import (
    DEFAULT_T_U_S,
    file_sha256,
    freshness_tag,
    has_relays,
    model_path,
    read_sidecar,
    relay_tag,
    sidecar,
    sidecar_path,
    timing_suffix,
    trained_app,
    trained_relay_to_server,
    write_model,
)
from experiments.plot import ci95
from experiments.records import provenance
from experiments.study import STUDY
from radios.config import MAX_TIME_S

MAX_EPISODES = 10_000
MAX_SEEDS = 100
POOLINGS = ("cumulative", "last")
CURVE_METRICS = ("departed", "arrived", "accidents", "cumulative_reward", "mean_reward", "mean_speed_m_s")


def parser() -> ArgumentParser:
    p = ArgumentParser(prog="python -m experiments.train", description=__doc__.splitlines()[0])
    p.add_argument("--mode", default="v2x", help=f"{', '.join(MODES)} (default v2x)")
    p.add_argument("--fedavg", default=None, help=f"override the mode's federation: {', '.join(FEDAVG_MODES)}")
    p.add_argument("--safety", default="informed", help=f"safety layer: {', '.join(SAFETY_MODES)} (default informed)")
    add_layer_options(p)
    add_decision_options(p)
    p.add_argument("--reward", default=STUDY.reward, help=f"reward form: {', '.join(REWARD_FORMS)} (default "
                   f"{STUDY.reward}, the study's, Flow's merge reward; capped: the paper's Eq. (1))")
    p.add_argument("--t-u", type=update_interval, default=DEFAULT_T_U_S,
                   help=f"update interval t_u, s (a multiple of the 0.1 s SUMO step; default {DEFAULT_T_U_S:g})")
    add_relay_option(p)
    p.add_argument("--initial-q", type=number(-1e6, 1e6), default=STUDY.initial_q,
                   help=f"every entry of the first model (> 0: optimistic; default {STUDY.initial_q:g}, the study's)")
    p.add_argument("--episodes", type=number(1, MAX_EPISODES, integer=True), required=True, help="episodes (>= 1)")
    p.add_argument("--episode-time", type=number(0, MAX_TIME_S, strict_low=True), required=True,
                   help="simulated seconds per episode (> 0)")
    p.add_argument("--flow-rate", type=number(0, 10_000), default=1400.0, help="merge-lane inflow, veh/h")
    p.add_argument("--departure-speed", type=number(0, 20), default=7.5, help="merge-lane departure speed, m/s")
    p.add_argument("--pooling", default=STUDY.pooling, choices=POOLINGS,
                   help=f"the next model: the visit-weighted average of every episode so far (cumulative) or the last "
                   f"episode's table (last) (default {STUDY.pooling}, the study's)")
    p.add_argument("--seeds", "--seed", type=seed_list, default=(0,),
                   help="training seed, or comma-separated seeds whose models are pooled (integers >= 0; default 0)")
    p.add_argument("--out", type=Path, default=Path("results"), help="results folder (models/ and the figure)")
    return p


def seed_list(text: str) -> tuple[int, ...]:
    """An argparse type: distinct integers >= 0, comma-separated, at most MAX_SEEDS of them."""
    parse = number(0, integer=True)
    seeds = tuple(int(parse(part)) for part in text.split(","))
    if len(set(seeds)) != len(seeds) or len(seeds) > MAX_SEEDS:
        raise argparse.ArgumentTypeError(f"{text!r} is not up to {MAX_SEEDS} distinct integers >= 0")
    return seeds


def episode_seed(seed: int, episode: int) -> int:
    """The traffic seed of one episode: the same for every mode (their curves see the same traffic)."""
    return zlib.crc32(f"train|{seed}|{episode}".encode()) & 0x7FFFFFFF


def episode_config(args: Any, seed: int, episode: int, prior: Path | None) -> RunConfig:
    """The run of one episode of training seed `seed`: the mode's preset with the options, from `prior`."""
    return build_config(args.mode, flow_rate_veh_h=args.flow_rate, departure_speed_m_s=args.departure_speed,
                        sim_time_s=args.episode_time, seed=episode_seed(seed, episode),
                        fedavg=None if args.mode == "none" else args.fedavg,  # "none" learns without FL
                        safety=layer_from_args(args, mode=args.safety), reward_form=args.reward, t_u_s=args.t_u,
                        initial_q=args.initial_q, prior=prior, relay_to_server=args.relay_to_server,
                        **decision_from_args(args, args.t_u))


def training_settings(args: Any, seed: int) -> dict[str, Any]:
    """How one seed's model is trained, as its sidecar stores it (JSON values: a stored one compares equal)."""
    first = episode_config(args, seed, 0, None)
    settings = {"mode": args.mode, "fedavg": first.app.fedavg, "safety": args.safety, "reward": args.reward,
                "t_u_s": args.t_u, "initial_q": args.initial_q, "pooling": args.pooling,
                "episodes": int(args.episodes), "episode_time_s": args.episode_time,
                "flow_rate_veh_h": args.flow_rate, "departure_speed_m_s": args.departure_speed,
                "seed": seed, "run_config": first.to_dict()}
    return json.loads(json.dumps(settings))


def train(args: Any) -> tuple[Path, list[dict[str, Any]]]:
    """Train (or reuse) each seed's model, pool them; return the model's path and its curve."""
    first = episode_config(args, args.seeds[0], 0, None)  # every value is checked before anything runs or is written
    model = model_path(args.mode, first.app, args.out / "models", relay_to_server=first.comm.relay_to_server)
    seed_models = [model] if len(args.seeds) == 1 else [seed_model_path(model, seed) for seed in args.seeds]
    for path in (*seed_models, model, *map(sidecar_path, (*seed_models, model)),
                 curves_path(args.out, first.app)):
        check_output("--out", path)
    accumulate = learner_kind(first.app.learner).accumulate
    if accumulate is None and (args.pooling == "cumulative" or len(args.seeds) > 1):
        raise UsageError(f"argument --pooling: the {first.app.learner} learner cannot pool models: use last "
                         "and one seed")
    curves = [train_seed(args, seed, path, accumulate) for seed, path in zip(args.seeds, seed_models, strict=True)]
    if len(args.seeds) == 1:
        return model, curves[0]
    seeds = [{"seed": seed, "model": str(path.relative_to(model.parent)), "sha256": file_sha256(path),
              "git_revision": read_sidecar(sidecar_path(path)).get("git_revision")}
             for seed, path in zip(args.seeds, seed_models, strict=True)]
    training = {**training_settings(args, args.seeds[0]), "seed": None, "seeds": list(args.seeds),
                "seed_models": seeds}
    curve = mean_curve(curves)
    write_model(model, pooled_seeds(seed_models, accumulate),  # type: ignore[arg-type]
                {**sidecar(model, first.app.states, training, curve), "seed_curves": curves, **provenance()})
    return model, curve


def seed_model_path(model: Path, seed: int) -> Path:
    """Where the model of one training seed of a pooled model lives: `seeds/<name>_seed<seed>.npz`."""
    return model.parent / "seeds" / f"{model.stem}_seed{seed}{model.suffix}"


def train_seed(args: Any, seed: int, model: Path, accumulate: Any) -> list[dict[str, Any]]:
    """Train the model of one training seed into `model` (or reuse the one there, trained with the same
    settings and whole); return its curve."""
    settings = training_settings(args, seed)
    name = model.stem
    reused = reusable_curve(model, settings)
    if reused is not None:
        print(f"{name}: reusing {model} (trained with the same settings)", file=sys.stderr)
        return reused
    revision = provenance()  # of the code that runs, taken before it runs
    curve: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory(prefix=f"train-{name}-") as scratch:
        prior: Path | None = None
        for episode in range(int(args.episodes)):
            pooled = Path(scratch) / f"episode{episode}.npz"
            result = run(episode_config(args, seed, episode, prior), save_model=pooled)
            if args.pooling == "cumulative" and prior is not None:
                accumulate(prior, pooled)
            m = result.metrics
            curve.append({"episode": episode, "seed": result.config.seed, "departed": result.departed,
                          "arrived": result.arrived, "accidents": result.accidents,
                          "cumulative_reward": m["cumulative_reward"],
                          "mean_reward": m["cumulative_reward"] / max(m["q_updates"], 1),
                          "mean_speed_m_s": result.mean_speed_m_s})
            print(f"{name} episode {episode}: {result.summary()}", file=sys.stderr)
            prior = pooled
        states = episode_config(args, seed, 0, None).app.states
        write_model(model, prior.read_bytes(), {**sidecar(model, states, settings, curve), **revision})  # type: ignore[union-attr]
    return curve


def reusable_curve(model: Path, settings: dict[str, Any]) -> list[dict[str, Any]] | None:
    """The curve of the model at `model` if it was trained with `settings` and matches its digest, else None."""
    try:
        meta = read_sidecar(sidecar_path(model))
        same = meta["training"] == settings and meta["sha256"] == file_sha256(model)
    except (OSError, ValueError):
        return None
    return meta["curve"] if same else None


def pooled_seeds(seed_models: Sequence[Path], accumulate: Any) -> bytes:
    """The model file of the visit-weighted average of the seeds' models (the learner's own pooling)."""
    with tempfile.TemporaryDirectory(prefix="pool-") as scratch:
        pooled = Path(scratch) / "pooled.npz"
        shutil.copyfile(seed_models[0], pooled)
        for seed_model in seed_models[1:]:
            both = Path(scratch) / "both.npz"
            shutil.copyfile(seed_model, both)
            accumulate(pooled, both)
            both.replace(pooled)
        return pooled.read_bytes()


def mean_curve(curves: Sequence[list[dict[str, Any]]]) -> list[dict[str, Any]]:
    """Episode by episode, the mean over the seeds' curves of each metric, and its 95 % CI half-width."""
    rows = []
    for episode, per_seed in enumerate(zip(*curves, strict=True)):
        row: dict[str, Any] = {"episode": episode, "seeds": len(per_seed)}
        for metric in CURVE_METRICS:
            values = pd.Series([r[metric] for r in per_seed], dtype=float)
            row[metric] = float(values.mean())
            row[f"{metric}_ci95"] = ci95(values)
        rows.append(row)
    return rows


def curves_path(out: Path, app: AppConfig) -> Path:
    """`train_<safety>.png`, then `models.timing_suffix` (`_tu1`, `_fresh10s`, `_1s-made`) for another update
    interval, freshness horizon or decision timing."""
    return out / f"train_{app.safety.label}{timing_suffix(app)}.png"


def sidecar_curve(side: Path, app: AppConfig) -> tuple[str, np.ndarray, dict[str, tuple]] | None:
    """The legend label, episodes and (mean, 95 % CI half-width or None) per drawn metric of the curve in the
    sidecar `side`; None if its model has another timing than `app`'s; ValueError naming `side` if it is no
    model's sidecar."""
    meta = read_sidecar(side)
    training = meta["training"]
    try:
        if timing_suffix(trained_app(training)) != timing_suffix(app):  # (the glob matched the layer)
            return None
        relay = relay_tag(trained_relay_to_server(training)) if has_relays(training["mode"]) else ""
        label = f"{training['mode']} ({training['fedavg']}, {training['reward']}{f', {relay}' if relay else ''})"
        seeds = training.get("seeds")
        label += f", {len(seeds)} seeds" if seeds else ""
        episodes = np.array([row["episode"] for row in meta["curve"]], dtype=float)
        curves = {metric: (np.array([row[metric] for row in meta["curve"]], dtype=float),
                           np.array([row[f"{metric}_ci95"] for row in meta["curve"]], dtype=float) if seeds else None)
                  for metric in ("mean_reward", "accidents")}
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"{side}: its training settings or curve are not a model's ({exc!r})") from None
    return label, episodes, curves


def plot_curves(models_dir: Path, app: AppConfig, out: Path) -> Path:
    """The learning curves of every model of `app`'s safety layer, update interval and decision timing, side by
    side: reward and accidents per episode."""
    safety = app.safety.label
    freshness = f", freshness {app.freshness_s:g} s" if freshness_tag(app.freshness_s) else ""
    fig, (reward_ax, accident_ax) = plt.subplots(1, 2, figsize=(10.0, 4.0), dpi=120)
    for side in sorted(models_dir.glob(f"*_{safety}_*.json")):
        try:  # a stray or broken file beside the models costs its curve only, not the figure of those trained
            drawn = sidecar_curve(side, app)
        except (OSError, ValueError) as exc:
            print(f"experiments.train: left out of the curves: {exc}", file=sys.stderr)
            continue
        if drawn is None:
            continue
        label, episodes, curves = drawn
        for ax, metric in ((reward_ax, "mean_reward"), (accident_ax, "accidents")):
            mean, half = curves[metric]
            line, = ax.plot(episodes, mean, marker="o", label=label)
            if half is not None:  # pooled over seeds: the mean's 95 % confidence interval
                ax.fill_between(episodes, mean - half, mean + half, color=line.get_color(), alpha=0.2)
    reward_ax.set(xlabel="episode", ylabel="mean reward per update",
                  title=f"Training (safety {safety},\nt_u {app.t_u_s:g} s{freshness}, decisions {app.decision_label})")
    accident_ax.set(xlabel="episode", ylabel="accidents per episode")
    for ax in (reward_ax, accident_ax):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    path = curves_path(out, app)
    with atomic_file(path, binary=True) as file:
        fig.savefig(file, format="png")
    plt.close(fig)
    return path


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    model, curve = train(args)
    figure = plot_curves(model.parent, episode_config(args, args.seeds[0], 0, None).app, args.out)
    last = curve[-1]
    print(f"{model} ({len(curve)} episodes; last: accidents={last['accidents']} departed={last['departed']} "
          f"mean_reward={last['mean_reward']:.3f}) {figure}")
    return 0


if __name__ == "__main__":
    sys.exit(run_cli("experiments.train", main))
