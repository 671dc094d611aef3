"""Run records: atomic JSON and the revision they name."""

from __future__ import annotations

import json
import subprocess

from experiments import records


def _git(repo, *args: str) -> str:
    return subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", *args], cwd=repo, check=True,
                          capture_output=True, text=True).stdout.strip()


def test_revision_is_dirty_for_code_changes_but_not_for_results(tmp_path, monkeypatch):
    _git(tmp_path, "init", "-q")
    (tmp_path / "results").mkdir()
    (tmp_path / "results" / "run.json").write_text("{}")
    (tmp_path / "code.py").write_text("x = 1\n")
    _git(tmp_path, "add", ".")
    _git(tmp_path, "commit", "-q", "-m", "init")
    head = _git(tmp_path, "rev-parse", "HEAD")
    monkeypatch.setattr(records, "REPO_ROOT", tmp_path)
    assert records.git_revision() == head
    (tmp_path / "results" / "run.json").write_text('{"rerun": true}')  # a sweep rewrote a record
    assert records.git_revision() == head
    (tmp_path / "code.py").write_text("x = 2\n")
    assert records.git_revision() == head + "-dirty"


def test_records_are_written_whole(tmp_path):
    path = tmp_path / "a" / "b.json"
    records.write_json_atomic(path, {"accidents": 3})
    assert json.loads(path.read_text()) == {"accidents": 3}
    assert [p.name for p in path.parent.iterdir()] == ["b.json"]  # no temporary file left behind
