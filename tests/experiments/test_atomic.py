"""Outputs are written whole or not at all: a failed or interrupted write keeps the old file (and a model its
old sidecar), and leaves no temporary behind."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from experiments.atomic import atomic_file, atomic_files, write_text_atomic
from experiments.models import read_sidecar, sidecar_path, write_model
from experiments.records import checksum_problem, write_record

REPO = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": str(REPO)}
#: Writes under a 64 kB file-size limit (RLIMIT_FSIZE: the write fails with EFBIG as on a full disk).
LIMITED = """
import resource, signal, sys
from pathlib import Path
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
resource.setrlimit(resource.RLIMIT_FSIZE, (65536, 65536))
from experiments.{module} import {function}
try:
    {call}
except OSError as exc:
    print(exc.errno, file=sys.stderr)
    sys.exit(3)
"""


def _limited(module: str, function: str, call: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    code = LIMITED.format(module=module, function=function, call=call)
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=ENV, cwd=cwd,
                          timeout=120, check=False)


def test_an_error_while_writing_keeps_the_old_file_and_no_temporary(tmp_path):
    path = tmp_path / "table.csv"
    write_text_atomic(path, "old\n")
    with pytest.raises(RuntimeError), atomic_file(path) as file:
        file.write("new, half")
        raise RuntimeError("killed mid-write")
    assert path.read_text() == "old\n" and os.listdir(tmp_path) == ["table.csv"]


def test_a_full_disk_keeps_the_old_record_whole(tmp_path):
    write_record(tmp_path / "r.json", {"accidents": 1})
    done = _limited("records", "write_record", "write_record(Path('r.json'), {'accidents': 2, 'pad': 'x' * 100000})",
                    tmp_path)
    assert done.returncode == 3, done.stderr
    record = json.loads((tmp_path / "r.json").read_text())
    assert record["accidents"] == 1 and checksum_problem(record) is None
    assert os.listdir(tmp_path) == ["r.json"]


def test_a_full_disk_while_writing_a_model_keeps_the_old_pair(tmp_path):
    model = tmp_path / "m.npz"
    write_model(model, b"old model", {"curve": [], "training": {}, "state_space": {}})
    done = _limited("models", "write_model", "write_model(Path('m.npz'), b'x' * 100000, {'curve': [], "
                    "'training': {}, 'state_space': {}})", tmp_path)
    assert done.returncode == 3, done.stderr
    assert model.read_bytes() == b"old model"
    assert read_sidecar(sidecar_path(model))["sha256"] == hashlib.sha256(b"old model").hexdigest()
    assert sorted(os.listdir(tmp_path)) == ["m.json", "m.npz"]


def test_the_sidecar_is_renamed_last_so_it_never_vouches_for_a_model_not_in_place(tmp_path):
    first, second = tmp_path / "model.npz", tmp_path / "model.json"
    with pytest.raises(OSError), atomic_files(first, tmp_path / "missing" / "x" / "side.json") as (f, _):
        f.write(b"never")
        (tmp_path / "missing").rmdir()  # the second file's folder goes away before the renames
        (tmp_path / "missing").write_text("a file now")
    assert not first.exists() and not second.exists()


def test_lte_digest_save_into_a_full_disk_is_one_line_exit_2_and_keeps_the_old_file(tmp_path):
    (tmp_path / "d.json").write_text('{"digests": {}}\n')
    code = ("import resource, signal, sys; signal.signal(signal.SIGXFSZ, signal.SIG_IGN); "
            "resource.setrlimit(resource.RLIMIT_FSIZE, (16, 16)); "
            "from experiments.bench.lte_digest import main; from experiments.cli import run_cli; "
            "sys.exit(run_cli('lte_digest', main, ['--only', 'superseded', '--save', 'd.json']))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=ENV, cwd=tmp_path,
                          timeout=300, check=False)
    assert done.returncode == 2, done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and "File too large" in done.stderr
    assert (tmp_path / "d.json").read_text() == '{"digests": {}}\n' and os.listdir(tmp_path) == ["d.json"]
