"""Trained models (Algorithm 1's getTrainedModel): where they live and how a run checks one before using it.

A model is the file a learner saves (`cosim.learner.Learner.save`; for the tabular one a Q-table `.npz`,
`cosim.qtable_file`) beside a JSON sidecar holding the SHA-256 of the model file, the state space it was
trained for, the training settings and the learning curve.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

from cosim.appconfig import AppConfig, CommConfig, mode_preset
from cosim.learners import learner_kind
from cosim.runconfig import RunConfig
from cosim.safety import JUNCTION_MODELS, LAYER_CHOICES, PRECEDENCES, SAFETY_MODES, YIELD_POINTS, SafetyConfig
from cosim.state import StateSpace
from experiments.atomic import atomic_files
from experiments.cli import UsageError
from experiments.records import record_json
from experiments.study import STUDY

MODELS_DIR = Path("results") / "models"


DEFAULT_T_U_S = AppConfig().t_u_s
DEFAULT_DECISION = AppConfig().decision_label
DEFAULT_FRESHNESS_S = AppConfig().freshness_s
#: Every safety layer's label (`SafetyConfig.label`: its mode, then -stopline, -lanes and -radar for those
#: choices).
LAYER_LABELS = tuple(SafetyConfig(mode=mode, yield_at=at, junction=junction, precedence=first).label
                     for mode in SAFETY_MODES for at in YIELD_POINTS for junction in JUNCTION_MODELS
                     for first in PRECEDENCES)
#: What a run's vehicles start from: an empty table, the model trained for the run's own settings, or the
#: model trained for them behind another safety layer (`trained-informed` under `off`: the same learners
#: without the layer they were trained behind; `trained-informed-stopline-lanes`: behind that layer).
PRIORS = ("none", "trained", *(f"trained-{layer}" for layer in LAYER_LABELS))


def t_u_tag(t_u_s: float) -> str:
    """How names tell an update interval apart: "" for the paper's 0.1 s, else e.g. "tu1"."""
    return "" if t_u_s == DEFAULT_T_U_S else f"tu{t_u_s:g}"


def freshness_tag(freshness_s: float, reference_s: float = DEFAULT_FRESHNESS_S) -> str:
    """How names tell a freshness horizon apart: "" for the reference (`AppConfig`'s 1 s for records and models,
    the study's at the run's t_u for figures), else e.g. "fresh10s"."""
    return "" if freshness_s == reference_s else f"fresh{freshness_s:g}s"


def model_name(mode: str, app: AppConfig, relay_to_server: str = CommConfig.relay_to_server) -> str:
    """`<mode>_<fedavg>_<safety>_<reward>`, then `_tu<t_u>` for an update interval other than 0.1 s,
    `_fresh<S>s` for a freshness horizon other than 1 s, `_<decision>` for decisions other than every t_u
    crediting the action chosen (`AppConfig.decision_label`) and `_relay-<setting>` for a mode with relays whose
    server keeps other than frames: one trained model per mode, federation, safety layer (`SafetyConfig.label`),
    reward, update interval, freshness horizon, decision timing and, where relays carry messages, what the server
    keeps of them (what a table learnt depends on all of them)."""
    relay = relay_tag(relay_to_server) if has_relays(mode) else ""
    return f"{mode}_{app.fedavg}_{app.safety.label}_{app.reward_form}{timing_suffix(app)}{f'_{relay}' if relay else ''}"


def relay_tag(relay_to_server: str) -> str:
    """What names add for what the relay server keeps: "" for `frame`, else e.g. "relay-messages"."""
    return "" if relay_to_server == "frame" else f"relay-{relay_to_server}"


def has_relays(mode: str) -> bool:
    """Whether the mode's fleet has dual-radio (type 3) vehicles that relay, so that `relay_to_server` matters."""
    comm, _ = mode_preset(mode)
    return comm.kind == "radio" and comm.relay and comm.obu_shares[2] > 0


def trained_relay_to_server(training: dict[str, Any]) -> str:
    """What the relay server kept in a model's episodes, from its sidecar's training settings (`frame` in
    sidecars from before the option existed)."""
    return training.get("run_config", {}).get("comm", {}).get("relay_to_server", "frame")


def timing_suffix(app: AppConfig) -> str:
    """`_tu<t_u>` for an update interval other than 0.1 s, `_fresh<S>s` for a freshness horizon other than 1 s,
    then `_<decision>` for a decision timing other than Algorithm 1's (`decision_tag`): what names of models and
    their curves end with."""
    tags = (t_u_tag(app.t_u_s), freshness_tag(app.freshness_s), decision_tag(app.decision_label))
    return "".join(f"_{tag}" for tag in tags if tag)


def decision_tag(label: str) -> str:
    """How names tell a decision timing (`AppConfig.decision_label`) apart: "" for Algorithm 1 as printed, else
    the label (`1s-made`)."""
    return "" if label == DEFAULT_DECISION else label


def trained_app(training: dict[str, Any]) -> AppConfig:
    """The application a model's episodes ran, from its sidecar's training settings (the layer's choices and the
    decision timing from its run config; a sidecar from before a field existed holds runs with its default)."""
    stored = training.get("run_config", {}).get("app", {})
    layer = {k: v for k, v in stored.get("safety", {}).items() if k in LAYER_CHOICES}
    _, app = mode_preset(training["mode"])
    return replace(app, fedavg=training["fedavg"], safety=SafetyConfig(mode=training["safety"], **layer),
                   reward_form=training["reward"], t_u_s=training.get("t_u_s", DEFAULT_T_U_S),
                   decision_s=stored.get("decision_s"), credit=stored.get("credit", AppConfig.credit),
                   freshness_s=stored.get("freshness_s", DEFAULT_FRESHNESS_S))


def model_path(mode: str, app: AppConfig, models_dir: Path = MODELS_DIR, *,
               relay_to_server: str = CommConfig.relay_to_server) -> Path:
    return models_dir / f"{model_name(mode, app, relay_to_server)}.npz"


def sidecar_path(model: Path) -> Path:
    return model.with_suffix(".json")


def read_sidecar(path: Path) -> dict[str, Any]:
    """A model sidecar's JSON, checked for the fields every reader uses; ValueError naming the file and what is
    wrong (OSError if it cannot be read)."""
    try:
        meta = json.loads(path.read_bytes().decode())
    except ValueError as exc:  # (UnicodeDecodeError and JSONDecodeError are ValueErrors)
        raise ValueError(f"{path}: not UTF-8 JSON ({exc})") from None
    if not isinstance(meta, dict):
        raise ValueError(f"{path}: not a JSON object but {type(meta).__name__}")
    for name, kind in (("sha256", str), ("state_space", dict), ("training", dict), ("curve", list)):
        if not isinstance(meta.get(name), kind):
            raise ValueError(f"{path}: {name} is missing or not a JSON {kind.__name__}: not a model sidecar")
    return meta


def file_sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def sidecar(model: Path, states: StateSpace, training: dict[str, Any], curve: list[dict[str, Any]]) -> dict[str, Any]:
    """What is written beside a model (`write_model` adds its digest): its state space, how it was trained, its
    curve."""
    return {"model": model.name, "state_space": asdict(states), "training": training, "curve": curve}


def write_model(model: Path, content: bytes, meta: dict[str, Any]) -> None:
    """Write the model file `content` and its sidecar `meta` (with the content's SHA-256 and a record checksum)
    so that a reader sees the old pair or the new one: both go to temporaries first, then the model is renamed
    into place and the sidecar last. Between the two renames (or after a crash there) the sidecar's digest
    does not match the model, and `checked_prior` refuses the pair rather than use a mix."""
    record = {**meta, "sha256": hashlib.sha256(content).hexdigest()}
    with atomic_files(model, sidecar_path(model)) as (model_file, side_file):
        model_file.write(content)
        side_file.write(record_json(record).encode())


def train_command(mode: str, app: AppConfig, relay_to_server: str = CommConfig.relay_to_server) -> str:
    """The command that trains the model a run of `mode` with `app` starts from under `--prior trained`: the
    options where `app` differs from `experiments.train`'s defaults (the study's, `experiments.study`)."""
    options = f" --t-u {app.t_u_s:g}" if t_u_tag(app.t_u_s) else ""
    if app.decision_s != STUDY.decision_s:
        options += " --decision " + ("t_u" if app.decision_s is None else f"{app.decision_s:g}")
    options += f" --credit {app.credit}" if app.credit != STUDY.credit else ""
    options += f" --freshness {app.freshness_s:g}" if app.freshness_s != STUDY.freshness_s(app.t_u_s) else ""
    options += (f" --relay-to-server {relay_to_server}" if relay_to_server != STUDY.relay_to_server and has_relays(mode)
                else "")
    layer = "".join(f" --{name.replace('_', '-')} {getattr(app.safety, name)}" for name in LAYER_CHOICES
                    if app.safety.mode == "informed" and getattr(app.safety, name) != getattr(STUDY.layer, name))
    return (f"python -m experiments.train --mode {mode} --fedavg {app.fedavg} --safety {app.safety.mode}"
            f"{layer} --reward {app.reward_form}{options} --episodes K --episode-time S")


def checked_prior(option: str, model: Path, mode: str, app: AppConfig,
                  relay_to_server: str = CommConfig.relay_to_server) -> Path:
    """`model` if it is a whole model of `app`'s learner trained for its state space; else UsageError naming
    `option` (and, for a missing model, the command that trains it)."""
    states = app.states
    if not model.is_file():
        command = train_command(mode, app, relay_to_server)
        raise UsageError(f"argument {option}: no trained model {model}: train it with `{command}`, or start "
                         f"from empty tables with {option} none")
    side = sidecar_path(model)
    try:
        meta = read_sidecar(side)
    except FileNotFoundError:
        raise UsageError(f"argument {option}: {side}, the model's sidecar, is missing") from None
    except (OSError, ValueError) as exc:
        raise UsageError(f"argument {option}: {exc}") from None
    digest, space = meta["sha256"], meta["state_space"]
    if file_sha256(model) != digest:
        raise UsageError(f"argument {option}: {model} does not match its sidecar's digest (truncated or changed)")
    if space != json.loads(json.dumps(asdict(states))):  # (as a JSON round trip stores it: lists, not tuples)
        raise UsageError(f"argument {option}: {model} was trained for another state space")
    model_states = learner_kind(app.learner).model_states
    if model_states is None:
        raise UsageError(f"argument {option}: the {app.learner} learner has no model files")
    try:
        n_states = model_states(model)
    except (OSError, ValueError) as exc:  # (the error names the file and what is wrong with it)
        raise UsageError(f"argument {option}: not a {app.learner} model: {exc}") from None
    if n_states != states.n_states:
        raise UsageError(f"argument {option}: {model} has {n_states} states, not {states.n_states}")
    return model


def prior_app(app: AppConfig, prior: str) -> AppConfig:
    """The application whose trained model `prior` (one of PRIORS) names: the run's own, or for
    `trained-<layer>` the run's behind that safety layer."""
    layer = prior.removeprefix("trained-")
    return app if layer == prior else replace(app, safety=SafetyConfig.from_label(layer))


def check_run_prior(config: RunConfig, mode: str, prior: str = "trained") -> None:
    """`checked_prior` of the model a run of `mode` starts from, if it starts from one (naming --prior);
    `prior` is what was asked for (PRIORS or a path), so a missing model names the right train command."""
    if config.app is not None and config.app.qlearning.prior_path is not None:
        if prior not in PRIORS and not Path(prior).is_file():  # (neither a name nor a model: say what is accepted)
            raise UsageError(f"argument --prior: {prior!r} is neither none, trained, trained-<safety layer> "
                             f"(e.g. trained-{LAYER_LABELS[0]}) nor an existing model .npz file")
        app = prior_app(config.app, prior) if prior in PRIORS else config.app
        checked_prior("--prior", Path(config.app.qlearning.prior_path), mode, app, config.comm.relay_to_server)
