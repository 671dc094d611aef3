"""Messages that name what the user typed and what it accepts: one stderr line, exit status 2."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest

from experiments import plot, run, sweep, train
from experiments.cli import run_cli

MAINS = {"run": run.main, "sweep": sweep.main, "train": train.main, "plot": plot.main}
TRAIN = ("--episodes", "1", "--episode-time", "5")
REPO = Path(__file__).resolve().parents[2]
STUDY_V2X = "v2x_scalars_informed-stopline-lanes-radar_flow_merge_1s-shielded_relay-messages"


def _one_line(capsys, command: str, *argv: str) -> str:
    status = run_cli(f"experiments.{command}", MAINS[command], list(argv))
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1, err
    return err[0]


@pytest.mark.parametrize("command,extra", [("run", ()), ("sweep", ("flow_rate",)), ("train", TRAIN)])
def test_a_t_u_off_the_sumo_step_names_t_u_and_what_it_accepts(capsys, tmp_path, command, extra):
    line = _one_line(capsys, command, *extra, "--t-u", "0.15", "--out", str(tmp_path / "o"))
    assert "argument --t-u: '0.15' is not a multiple of the 0.1 s SUMO step" in line and "decision_s" not in line


def test_a_t_u_that_does_not_divide_the_decision_interval_names_both_options(capsys, tmp_path):
    line = _one_line(capsys, "run", "--t-u", "0.3", "--sim-time", "1", "--out", str(tmp_path / "r.json"))
    assert line.startswith("experiments.run: error: arguments --t-u and --decision: t_u 0.3 s does not divide the "
                           "decision interval 1 s")
    assert "--decision t_u" in line


def test_a_prior_that_is_neither_a_name_nor_a_file_says_what_is_accepted(capsys, tmp_path):
    line = _one_line(capsys, "run", "--prior", "nope", "--sim-time", "1", "--out", str(tmp_path / "r.json"))
    assert "argument --prior: 'nope' is neither none, trained, trained-<safety layer>" in line
    assert "nor an existing model .npz file" in line and "experiments.train" not in line


def test_a_plain_text_prior_is_not_called_pickled_data(capsys, tmp_path):
    prior = tmp_path / "prior.npz"
    prior.write_text("not a model\n")
    meta = json.loads((REPO / "results" / "models" / f"{STUDY_V2X}.json").read_text())
    (tmp_path / "prior.json").write_text(json.dumps({**meta, "sha256": hashlib.sha256(prior.read_bytes()).hexdigest()}))
    line = _one_line(capsys, "run", "--prior", str(prior), "--sim-time", "1", "--out", str(tmp_path / "r.json"))
    assert "pickled" not in line and f"{prior}: not an .npz archive (no zip header)" in line


@pytest.mark.parametrize("command,extra", [("run", ()), ("train", TRAIN)])
def test_a_negative_freshness_in_update_intervals_is_judged_as_a_value(capsys, tmp_path, command, extra):
    line = _one_line(capsys, command, *extra, "--freshness", "-1t_u", "--out", str(tmp_path / "o"))
    assert "argument --freshness: '-1t_u' is not a number of seconds" in line and "expected one argument" not in line


def test_plot_into_a_file_names_it_in_one_line(capsys, tmp_path):
    not_a_folder = tmp_path / "figures.png"
    not_a_folder.write_bytes(b"png")
    line = _one_line(capsys, "plot", "--out", str(not_a_folder))
    assert line == f"experiments.plot: error: argument --out: {not_a_folder} is a file, not the folder of the " \
                   "sweeps' CSVs"
    assert not_a_folder.read_bytes() == b"png"
