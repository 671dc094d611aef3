"""Faults during a sweep cost only what they hit: a run whose worker is killed is tried once more, then recorded
as failed with the error and reported; a full disk stops the sweep with one line and no torn record."""

from __future__ import annotations

import json
import os
import resource
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import experiments.sweep as sweep_module
from experiments.cluster import connect
from experiments.record_check import record_problem
from experiments.sweep import run_sweep
from experiments.sweeps import SWEEPS, plan

REPO = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": str(REPO)}
SPEC = plan(SWEEPS["flow_rate"], seeds=1, modes=("none",), fedavgs=("scalars",), values=(1000.0,),
            sim_time_s=20.0)[0]


def _kill_workers_running_it(client, times: int, kills: list[int]) -> None:
    """SIGKILL the worker processing a task, `times` times (each time the task runs again), as the OOM killer."""
    deadline = time.monotonic() + 300
    while len(kills) < times and time.monotonic() < deadline:
        busy = [worker for worker, tasks in client.processing().items() if tasks]
        if busy:
            pid = client.run(os.getpid, workers=busy)[busy[0]]
            os.kill(pid, signal.SIGKILL)
            kills.append(pid)
            while busy[0] in client.scheduler_info()["workers"] and time.monotonic() < deadline:
                time.sleep(0.05)  # until the scheduler has seen it go
        time.sleep(0.05)


def test_a_run_whose_worker_is_killed_twice_is_retried_once_then_recorded_failed(tmp_path):
    client = connect(None, 1)
    try:
        kills: list[int] = []
        killer = threading.Thread(target=_kill_workers_running_it, args=(client, 2, kills))
        killer.start()
        done, failed = run_sweep([SPEC], tmp_path, client, progress=False)
        killer.join()
        assert len(kills) == 2  # the run was started again after the first kill
        assert done == 1 and [s for s, _ in failed] == [SPEC] and "KilledWorker" in failed[0][1]
        record = json.loads(sweep_module.record_path(tmp_path, SPEC).read_text())
        assert record["status"] == "failed" and record_problem(record, SPEC) is None
        assert run_sweep([SPEC], tmp_path, client, retry_failed=True, progress=False) == (1, [])
    finally:
        client.close()


def test_a_full_disk_stops_the_sweep_in_one_line_exit_2_with_no_torn_record(tmp_path):
    """Under a 6 kB file-size limit (RLIMIT_FSIZE: EFBIG, as a full disk's ENOSPC) a record (about 9 kB) cannot
    be written, while SUMO's 3 kB network can."""
    kept = tmp_path / "runs" / "sim_time" / "notes.json"
    kept.parent.mkdir(parents=True)
    kept.write_text("{}")

    def limit() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (6000, 6000))

    done = subprocess.run([sys.executable, "-m", "experiments.sweep", "sim_time", "--values", "20", "--modes", "none",
                           "--seeds", "1", "--prior", "none", "--workers", "1", "--out", str(tmp_path),
                           "--no-progress"], capture_output=True, text=True, timeout=600, check=False,
                          env={**ENV, "COSIM_CACHE": str(tmp_path / "cache")}, preexec_fn=limit)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "File too large: the 0 records written before are kept" in lines[0], lines
    assert [p.name for p in kept.parent.iterdir()] == ["notes.json"]  # no torn record, no temporary
