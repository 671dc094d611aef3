"""`python -m experiments.train`: models trained over episodes, checked before a run starts from them."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from cosim.appconfig import mode_preset
from cosim.qtable_file import load_q_table, visit_weighted
from cosim.state import StateSpace
from experiments.models import checked_prior, model_path, trained_app, trained_relay_to_server
from experiments.study import STUDY

REPO = Path(__file__).resolve().parents[2]
#: The V2X model `experiments.train --mode v2x` writes with its defaults, the study's (`experiments.study`).
STUDY_V2X = "v2x_scalars_informed-stopline-lanes-radar_flow_merge_1s-shielded_relay-messages"
ENV = {**os.environ, "PYTHONPATH": str(REPO)}


def _cli(module: str, *args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", module, *args], capture_output=True, text=True, env=ENV,
                          cwd=cwd, timeout=600, check=False)


@pytest.fixture(scope="module")
def trained(tmp_path_factory) -> Path:
    """A v2x model of two 30 s episodes (a quick command, as docs/training.md's), in its own results folder."""
    root = tmp_path_factory.mktemp("trained")
    done = _cli("experiments.train", "--mode", "v2x", "--episodes", "2", "--episode-time", "30", cwd=root)
    assert done.returncode == 0, done.stderr
    return root


def test_training_writes_the_model_its_sidecar_and_the_curves(trained):
    model = trained / "results" / "models" / f"{STUDY_V2X}.npz"
    meta = json.loads(model.with_suffix(".json").read_text())
    q, visits = load_q_table(model)
    assert visits.sum() > 0 and q.shape == (StateSpace().n_states, 3)
    assert meta["sha256"] == hashlib.sha256(model.read_bytes()).hexdigest()
    assert [row["episode"] for row in meta["curve"]] == [0, 1]
    assert len({row["seed"] for row in meta["curve"]}) == 2  # each episode its own traffic
    assert meta["training"]["mode"] == "v2x" and meta["training"]["safety"] == "informed"
    assert meta["training"]["run_config"]["app"]["safety"]["yield_at"] == STUDY.yield_at
    assert (meta["training"]["initial_q"], meta["training"]["pooling"]) == (STUDY.initial_q, STUDY.pooling)
    assert (trained / "results" / "train_informed-stopline-lanes-radar_1s-shielded.png").stat().st_size > 10_000


def test_a_run_starts_from_the_trained_model(trained):
    done = _cli("experiments.run", "--mode", "v2x", "--sim-time", "10", "--prior", "trained", "--out", "run.json",
                cwd=trained)
    assert done.returncode == 0, done.stderr
    record = json.loads((trained / "run.json").read_text())
    assert record["config"]["app"]["qlearning"]["prior_path"] == f"results/models/{STUDY_V2X}.npz"


def test_a_model_for_another_state_space_or_a_changed_file_is_refused(trained, tmp_path):
    model = trained / "results" / "models" / f"{STUDY_V2X}.npz"
    meta = json.loads(model.with_suffix(".json").read_text())
    (tmp_path / "other.npz").write_bytes(model.read_bytes())
    meta["state_space"]["headway_edges_s"] = [1.0, 2.0]
    (tmp_path / "other.json").write_text(json.dumps(meta))
    (tmp_path / "cut.npz").write_bytes(model.read_bytes()[:200])
    (tmp_path / "cut.json").write_text(model.with_suffix(".json").read_text())
    for name, says in (("other.npz", "another state space"), ("cut.npz", "digest"),
                       ("none.npz", "nor an existing model .npz file")):
        done = _cli("experiments.run", "--sim-time", "10", "--prior", str(tmp_path / name), "--out", "r.json",
                    cwd=tmp_path)
        assert done.returncode == 2 and says in done.stderr and len(done.stderr.strip().splitlines()) == 1
        assert not (tmp_path / "r.json").exists()


def test_a_missing_trained_model_names_the_train_command(tmp_path):
    done = _cli("experiments.run", "--mode", "oracle", "--prior", "trained", cwd=tmp_path)
    assert done.returncode == 2
    command = "experiments.train --mode oracle --fedavg scalars --safety informed --reward flow_merge --episodes"
    assert command in done.stderr  # the study's settings are train's defaults
    assert list(tmp_path.iterdir()) == []


def test_a_decision_timing_trains_its_own_model_and_runs_find_it_by_that_timing(tmp_path):
    """`--decision t_u --credit chosen` (Algorithm 1 as printed, not the study's): the model and its curves
    carry the timing in their names (here none: names tag what differs from Algorithm 1); a run with the same
    timing starts from it, one with another asks for that timing's model, naming its command."""
    timing = ("--decision", "t_u", "--credit", "chosen")
    done = _cli("experiments.train", "--mode", "oracle", "--episodes", "1", "--episode-time", "10", *timing,
                cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    model = tmp_path / "results" / "models" / "oracle_scalars_informed-stopline-lanes-radar_flow_merge.npz"
    meta = json.loads(model.with_suffix(".json").read_text())
    assert meta["training"]["run_config"]["app"]["decision_s"] is None
    assert meta["training"]["run_config"]["app"]["credit"] == "chosen"
    assert (tmp_path / "results" / "train_informed-stopline-lanes-radar.png").is_file()
    done = _cli("experiments.run", "--mode", "oracle", "--sim-time", "5", "--prior", "trained", *timing,
                "--out", "run.json", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    app = json.loads((tmp_path / "run.json").read_text())["config"]["app"]
    assert app["qlearning"]["prior_path"] == f"results/models/{model.name}" and app["decision_s"] is None
    done = _cli("experiments.run", "--mode", "oracle", "--sim-time", "5", "--prior", "trained", "--decision", "t_u",
                cwd=tmp_path)
    assert done.returncode == 2
    assert "oracle_scalars_informed-stopline-lanes-radar_flow_merge_t_u-shielded.npz" in done.stderr
    assert "--reward flow_merge --decision t_u --episodes K" in done.stderr


@pytest.mark.parametrize(("args", "names"), [
    (["--episodes", "0", "--episode-time", "30"], "--episodes"),
    (["--episodes", "2", "--episode-time", "0"], "--episode-time"),
    (["--episodes", "2", "--episode-time", "nan"], "--episode-time"),
    (["--episodes", "2", "--episode-time", "30", "--mode", "v2v"], "mode"),
    (["--episodes", "2", "--episode-time", "30", "--reward", "speed"], "reward"),
    (["--episodes", "2", "--episode-time", "30", "--out", "file"], "--out"),
    (["--episodes", "2", "--episode-time", "30", "--pooling", "mean"], "--pooling"),
    (["--episodes", "2", "--episode-time", "30", "--decision", "0"], "--decision"),
    (["--episodes", "2", "--episode-time", "30", "--decision", "0.15"], "--decision"),
    (["--episodes", "2", "--episode-time", "30", "--credit", "taken"], "credit"),
    (["--episodes", "2", "--episode-time", "30", "--relay-to-server", "copies"], "relay_to_server"),
])
def test_bad_input_is_one_line_exit_2_and_nothing_written(tmp_path, args, names):
    (tmp_path / "file").write_text("")
    done = _cli("experiments.train", *args, cwd=tmp_path)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and names in lines[0] and "Traceback" not in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def test_training_improves_the_oracle_fleet(tmp_path):
    """Five 60 s episodes in mode oracle with Flow's merge reward (which does not reward standing still), a
    decision every t_u and the visit-weighted average of the episodes: the last two episodes earn more per
    update than the first, because each starts from the pooled model. (With the study's 1 s decisions five
    episodes make too few updates to show it: 4.04 first, 3.39 over the last two; its models train 60 episodes
    of 120 s.)"""
    budget = ("--episodes", "5", "--episode-time", "60", "--decision", "t_u", "--credit", "chosen", "--pooling",
              "cumulative", "--initial-q", "0", "--yield-at", "at_once", "--junction", "point",
              "--precedence", "rule")
    done = _cli("experiments.train", "--mode", "oracle", *budget, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    model = tmp_path / "results" / "models" / "oracle_scalars_informed_flow_merge.json"
    curve = json.loads(model.read_text())["curve"]
    rewards = [row["mean_reward"] for row in curve]
    assert sum(rewards[-2:]) / 2 > rewards[0] + 0.05, rewards


def test_cumulative_pooling_is_the_visit_weighted_average_of_the_episodes():
    """Entry by entry: (3 * 1.0 + 1 * 5.0) / 4 = 2.0; an entry one episode visited takes its value; one
    nobody visited keeps the earlier model's."""
    earlier = (np.array([[1.0, 7.0, 9.0]]), np.array([[3, 0, 0]]))
    episode = (np.array([[5.0, 4.0, 8.0]]), np.array([[1, 2, 0]]))
    q, visits = visit_weighted(earlier, episode)
    assert q.tolist() == [[2.0, 4.0, 9.0]] and visits.tolist() == [[4, 2, 0]]


def test_every_committed_model_is_whole_and_named_for_what_it_was_trained_for():
    """Each model in results/models passes the check a run makes before starting from it, under the name
    its training settings give (so `--prior trained` of that mode, federation, safety, reward finds it)."""
    sidecars = sorted((REPO / "results" / "models").glob("*.json"))
    assert sidecars
    for side in sidecars:
        training = json.loads(side.read_text())["training"]
        app, relay = trained_app(training), trained_relay_to_server(training)
        model = side.with_suffix(".npz")
        assert model_path(training["mode"], app, side.parent, relay_to_server=relay) == model
        assert checked_prior("--prior", model, training["mode"], app, relay) == model


def test_several_training_seeds_are_pooled_visit_weighted_and_reused(tmp_path):
    """`--seeds 0,1`: each seed's model is the one `--seed` alone trains, the model is their visit-weighted
    average, its curve their mean; asked again, the seeds' models are reused, not retrained."""
    quick = ("--mode", "none", "--episodes", "2", "--episode-time", "20")
    pooled_root, alone_root = tmp_path / "pooled", tmp_path / "alone"
    pooled_root.mkdir()
    alone_root.mkdir()
    done = _cli("experiments.train", *quick, "--seeds", "0,1", cwd=pooled_root)
    assert done.returncode == 0, done.stderr
    assert _cli("experiments.train", *quick, "--seed", "1", cwd=alone_root).returncode == 0
    models = pooled_root / "results" / "models"
    name = "none_none_informed-stopline-lanes-radar_flow_merge_1s-shielded"
    seed0, seed1 = (load_q_table(models / "seeds" / f"{name}_seed{k}.npz") for k in (0, 1))
    alone = load_q_table(alone_root / "results" / "models" / f"{name}.npz")
    assert np.array_equal(seed1[0], alone[0]) and np.array_equal(seed1[1], alone[1])
    q, visits = load_q_table(models / f"{name}.npz")
    expected_q, expected_visits = visit_weighted(seed0, seed1)
    assert np.array_equal(q, expected_q) and np.array_equal(visits, expected_visits)
    meta = json.loads((models / f"{name}.json").read_text())
    assert meta["training"]["seeds"] == [0, 1] and [len(c) for c in meta["seed_curves"]] == [2, 2]
    for episode, row in enumerate(meta["curve"]):
        per_seed = [curve[episode]["mean_reward"] for curve in meta["seed_curves"]]
        assert row["mean_reward"] == pytest.approx(sum(per_seed) / 2) and row["mean_reward_ci95"] > 0
    model = models / f"{name}.npz"
    assert checked_prior("--prior", model, "none", _study_app("none")) == model
    again = _cli("experiments.train", *quick, "--seeds", "0,1", cwd=pooled_root)
    assert again.returncode == 0 and again.stderr.count("reusing") == 2 and "episode" not in again.stderr
    assert load_q_table(model)[0].tobytes() == q.tobytes()


def _study_app(mode: str):
    _, app = mode_preset(mode)
    return replace(app, fedavg="none" if mode == "none" else app.fedavg, safety=STUDY.layer, reward_form=STUDY.reward,
                   decision_s=STUDY.decision_s, credit=STUDY.credit)


@pytest.mark.parametrize("seeds", ["1,1", "a", "-1", "0,,1"])
def test_bad_training_seeds_are_one_line_exit_2_and_nothing_written(tmp_path, seeds):
    done = _cli("experiments.train", "--episodes", "1", "--episode-time", "10", "--seeds", seeds, cwd=tmp_path)
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1 and "--seeds" in lines[0]
    assert list(tmp_path.iterdir()) == []


def test_every_committed_pooled_model_is_its_seeds_models_pooled():
    """A committed model trained over several seeds is the visit-weighted average of the seeds' models committed
    under it, each of them whole (its digest) and trained with the pooled model's settings but its seed."""
    pooled = [side for side in sorted((REPO / "results" / "models").glob("*.json"))
              if json.loads(side.read_text())["training"].get("seeds")]
    for side in pooled:
        meta = json.loads(side.read_text())
        tables = []
        for entry in meta["training"]["seed_models"]:
            seed_model = side.parent / entry["model"]
            seed_meta = json.loads(seed_model.with_suffix(".json").read_text())
            assert hashlib.sha256(seed_model.read_bytes()).hexdigest() == entry["sha256"] == seed_meta["sha256"]
            settings = {k: v for k, v in seed_meta["training"].items() if k not in ("seed", "run_config")}
            assert settings == {k: v for k, v in meta["training"].items()
                                if k not in ("seed", "seeds", "seed_models", "run_config")}
            assert seed_meta["training"]["seed"] == entry["seed"]
            tables.append(load_q_table(seed_model))
        expected = tables[0]
        for table in tables[1:]:  # in seed order, one at a time, as a training pools its episodes
            expected = visit_weighted(expected, table)
        q, visits = load_q_table(side.with_suffix(".npz"))
        assert np.array_equal(q, expected[0]) and np.array_equal(visits, expected[1]), side.name
