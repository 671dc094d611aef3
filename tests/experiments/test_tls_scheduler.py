"""The multi-host recipe over TLS on one machine: a scheduler and a worker started with certificates made here,
and a sweep that reaches them with `--scheduler tls://` and Dask's `Security` from the environment."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": str(REPO)}
DASK = str(Path(sys.executable).parent / "dask")
SWEEP = ("sim_time", "--values", "20", "--modes", "none", "--seeds", "1", "--prior", "none", "--no-progress")


@pytest.fixture
def tls_cluster(tmp_path):
    """(address, environment with the client's TLS settings) of a TLS scheduler with one worker on loopback."""
    cert, key = tmp_path / "cert.pem", tmp_path / "key.pem"
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", str(key), "-out",
                    str(cert), "-days", "1", "-subj", "/CN=localhost"], check=True, capture_output=True)
    tls = ["--tls-ca-file", str(cert), "--tls-cert", str(cert), "--tls-key", str(key)]
    info = tmp_path / "scheduler.json"
    scheduler = subprocess.Popen([DASK, "scheduler", "--protocol", "tls", "--host", "127.0.0.1", "--port", "0",
                                  "--no-dashboard", "--scheduler-file", str(info), *tls], env=ENV,
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    worker = None
    try:
        deadline = time.monotonic() + 120
        while not info.is_file() and time.monotonic() < deadline:
            time.sleep(0.1)
        address = json.loads(info.read_text())["address"]
        worker = subprocess.Popen([DASK, "worker", address, "--nworkers", "1", "--nthreads", "1", "--no-dashboard",
                                   *tls], env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        client_env = {**ENV, "DASK_DISTRIBUTED__COMM__TLS__CA_FILE": str(cert),
                      "DASK_DISTRIBUTED__COMM__TLS__CLIENT__CERT": str(cert),
                      "DASK_DISTRIBUTED__COMM__TLS__CLIENT__KEY": str(key)}
        yield address, client_env
    finally:
        for proc in (worker, scheduler):
            if proc is not None:
                proc.terminate()
                proc.wait(timeout=60)


def _sweep(address: str, env: dict, out: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "experiments.sweep", *SWEEP, "--scheduler", address, "--out",
                           str(out)], capture_output=True, text=True, env=env, cwd=REPO, timeout=600, check=False)


def test_a_sweep_runs_over_tls_and_refuses_tls_without_its_settings(tls_cluster, tmp_path):
    address, env = tls_cluster
    assert address.startswith("tls://127.0.0.1:")
    bare = _sweep(address, ENV, tmp_path / "bare")
    assert bare.returncode == 2 and len(bare.stderr.strip().splitlines()) == 1
    assert "needs Dask's TLS settings: set DASK_DISTRIBUTED__COMM__TLS__CA_FILE" in bare.stderr
    done = _sweep(address, env, tmp_path / "out")
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("sim_time: 1/1 runs ok")
