"""One sweep per results folder: a second one is refused in one line (exit 2) and a dead sweep's lock is taken
over with a notice."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from experiments.cli import UsageError
from experiments.folder_lock import LOCK_NAME, folder_lock

REPO = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": str(REPO)}


def test_a_second_sweep_into_a_locked_folder_is_one_line_exit_2_and_touches_nothing(tmp_path):
    (tmp_path / "flow_rate-quick.csv").write_text("kept\n")
    with folder_lock(tmp_path, "--out"):
        done = subprocess.run([sys.executable, "-m", "experiments.sweep", "flow_rate", "--quick", "--modes", "none",
                               "--out", str(tmp_path), "--no-progress"], capture_output=True, text=True, env=ENV,
                              timeout=300, check=False)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "in use by another sweep" in lines[0] and f"pid {os.getpid()}" in lines[0]
    assert sorted(os.listdir(tmp_path)) == [LOCK_NAME, "flow_rate-quick.csv"]
    assert (tmp_path / "flow_rate-quick.csv").read_text() == "kept\n"
    assert (tmp_path / LOCK_NAME).read_text() == ""  # released


def test_the_lock_names_its_holder_and_a_second_holder_is_refused(tmp_path):
    with folder_lock(tmp_path, "--out"):
        assert json.loads((tmp_path / LOCK_NAME).read_text()) == {"pid": os.getpid(), "host": socket.gethostname()}
        with pytest.raises(UsageError, match="in use by another sweep"), folder_lock(tmp_path, "--out"):
            pass
    with folder_lock(tmp_path, "--out"):  # free again once released
        pass


def test_a_dead_sweeps_lock_on_this_host_is_taken_over_with_one_line(tmp_path, capsys):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True,
                          check=True)
    pid = int(dead.stdout)
    (tmp_path / LOCK_NAME).write_text(json.dumps({"pid": pid, "host": socket.gethostname()}))
    with folder_lock(tmp_path, "--out"):
        assert json.loads((tmp_path / LOCK_NAME).read_text())["pid"] == os.getpid()
    notice = capsys.readouterr().err.strip().splitlines()
    assert len(notice) == 1 and "taking over the stale lock" in notice[0] and f"pid {pid} is gone" in notice[0]


def test_a_lock_naming_another_host_is_refused(tmp_path):
    (tmp_path / LOCK_NAME).write_text(json.dumps({"pid": 1, "host": "elsewhere.example"}))
    with pytest.raises(UsageError, match=r"names a sweep on elsewhere\.example"), folder_lock(tmp_path, "--out"):
        pass
    assert json.loads((tmp_path / LOCK_NAME).read_text())["host"] == "elsewhere.example"
