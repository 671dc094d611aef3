"""Every loader turns a broken file into one error naming the file and what is wrong; the CLIs print one line
and exit 2, and nothing already on disk is lost."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cosim.qtable_file import load_q_table, save_q_table
from experiments.models import read_sidecar

REPO = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": str(REPO)}
COMMITTED = (REPO / "results" / "models"
             / "v2x_scalars_informed-stopline-lanes-radar_flow_merge_1s-shielded_relay-messages")


def _cli(module: str, *args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", module, *args], capture_output=True, text=True, env=ENV,
                          cwd=cwd, timeout=600, check=False)


def _broken_models(folder: Path) -> dict[str, Path]:
    """Copies of a committed model broken in each way a file can be, each with a sidecar whose digest matches."""
    whole = COMMITTED.with_suffix(".npz").read_bytes()
    contents = {"truncated": whole[: len(whole) // 2], "empty": b"", "text": b"q = 1\nvisits = 2\n",
                "header-only": whole[:100]}
    paths = {}
    for name, content in contents.items():
        model = folder / f"{name}.npz"
        model.write_bytes(content)
        meta = json.loads(COMMITTED.with_suffix(".json").read_text())
        meta["sha256"] = hashlib.sha256(content).hexdigest()
        model.with_suffix(".json").write_text(json.dumps(meta))
        paths[name] = model
    return paths


@pytest.mark.parametrize("name,problem", [("truncated", "truncated or corrupt"), ("empty", "empty"),
                                          ("text", "not an .npz archive"), ("header-only", "truncated or corrupt")])
def test_a_broken_model_file_is_one_value_error_naming_it(tmp_path, name, problem):
    model = _broken_models(tmp_path)[name]
    with pytest.raises(ValueError, match=problem) as error:
        load_q_table(model)
    assert str(model) in str(error.value) and "\n" not in str(error.value)


def test_a_q_table_of_other_arrays_or_dtypes_is_refused(tmp_path):
    cases = {"strings": {"q": np.array([["a"]]), "visits": np.zeros((1, 1), np.int64)},
             "float-visits": {"q": np.zeros((2, 3)), "visits": np.zeros((2, 3))},
             "nan": {"q": np.full((2, 3), np.nan), "visits": np.zeros((2, 3), np.int64)},
             "no-visits": {"q": np.zeros((2, 3))},
             "objects": {"q": np.array([None, 1], dtype=object), "visits": np.zeros(2, np.int64)}}
    for name, arrays in cases.items():
        path = tmp_path / f"{name}.npz"
        np.savez(path, format_version=np.int64(1), **arrays)
        with pytest.raises(ValueError, match=str(path)):
            load_q_table(path)
    save_q_table(tmp_path / "good.npz", np.ones((2, 3)), np.ones((2, 3), np.int64))
    assert load_q_table(tmp_path / "good.npz")[0].shape == (2, 3)


def test_run_from_a_broken_prior_is_one_line_exit_2_and_the_committed_model_is_untouched(tmp_path):
    before = COMMITTED.with_suffix(".npz").read_bytes()
    for name, model in _broken_models(tmp_path).items():
        done = _cli("experiments.run", "--mode", "v2x", "--sim-time", "1", "--prior", str(model),
                    "--out", "run.json", cwd=tmp_path)
        assert done.returncode == 2, (name, done.stderr)
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1 and str(model) in lines[0] and "Traceback" not in done.stderr, (name, done.stderr)
    assert not (tmp_path / "run.json").exists()
    assert COMMITTED.with_suffix(".npz").read_bytes() == before


def test_a_malformed_sidecar_is_one_value_error_naming_it(tmp_path):
    for name, text in {"not-json": "{", "list": "[1]", "no-digest": '{"state_space": {}}', "binary": "\udcff"}.items():
        side = tmp_path / f"{name}.json"
        side.write_bytes(text.encode(errors="surrogateescape"))
        with pytest.raises(ValueError, match=str(side)):
            read_sidecar(side)


def test_train_beside_a_stray_malformed_sidecar_keeps_the_model_and_draws_the_curves(tmp_path):
    models = tmp_path / "results" / "models"
    models.mkdir(parents=True)
    stray = models / "stray_informed-stopline-lanes-radar_x.json"
    stray.write_text("{not json")
    done = _cli("experiments.train", "--mode", "none", "--episodes", "1", "--episode-time", "5", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert f"left out of the curves: {stray.relative_to(tmp_path)}: not UTF-8 JSON" in done.stderr
    figure = tmp_path / "results" / "train_informed-stopline-lanes-radar_1s-shielded.png"
    assert list(models.glob("none_*.npz")) and figure.is_file()
    assert stray.read_text() == "{not json"
