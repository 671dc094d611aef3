"""Run records: atomic JSON, its permissions, its checksum and the revision it names."""

from __future__ import annotations

import json
import os
import stat
import subprocess

import pytest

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


@pytest.mark.parametrize(("umask", "mode"), [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_records_get_the_permissions_the_umask_leaves(tmp_path, umask, mode):
    previous = os.umask(umask)
    try:
        records.write_json_atomic(tmp_path / "r.json", {"accidents": 3})
    finally:
        os.umask(previous)
    assert stat.S_IMODE((tmp_path / "r.json").stat().st_mode) == mode


def test_a_record_is_written_with_the_checksum_of_its_content(tmp_path):
    path = tmp_path / "r.json"
    record = {"accidents": 3, "wall_s": 0.1 + 0.2, "metrics": {"aoi": float("nan"), "n": [1, 2]}, "error": "é"}
    records.write_record(path, record)
    read = json.loads(path.read_text())
    assert read[records.CHECKSUM].startswith("sha256:")
    assert records.checksum_problem(read) is None  # a JSON round trip keeps the checksum valid
    assert records.checksum_problem(record) is None  # no checksum (the committed records): nothing to check
    read["accidents"] = 999
    assert records.checksum_problem(read) == "its checksum does not match its content"
