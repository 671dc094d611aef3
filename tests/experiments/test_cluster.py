"""The local Dask cluster listens on loopback only, serves no HTTP routes, and an interrupt while it starts is
one line."""

from __future__ import annotations

import http.client
import os
import signal
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import psutil

from experiments.cluster import connect

REPO = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": str(REPO)}


def _listening(pids: set[int]) -> list[tuple[str, int]]:
    return [(c.laddr.ip, c.laddr.port) for pid in pids for c in psutil.Process(pid).net_connections("tcp")
            if c.status == psutil.CONN_LISTEN]


def _http_status(port: int) -> int | None:
    try:
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/health", timeout=5) as reply:
            return reply.status
    except urllib.error.HTTPError as error:
        return error.code
    except (OSError, ValueError, http.client.HTTPException):  # a Dask comm port: not HTTP
        return None


def test_the_local_cluster_listens_on_loopback_only_never_on_8787_and_serves_no_health_page():
    client = connect(None, 1)
    try:
        pids = {os.getpid(), *(child.pid for child in psutil.Process().children(recursive=True))}
        sockets = _listening(pids)
        assert sockets and all(ip == "127.0.0.1" for ip, _ in sockets), sockets
        assert 8787 not in {port for _, port in sockets}
        statuses = {port: _http_status(port) for _, port in sockets}
        assert 404 in statuses.values() and 200 not in statuses.values(), statuses  # the HTTP servers Dask keeps
    finally:
        client.close()


def test_sigterm_while_the_cluster_starts_is_one_line(tmp_path):
    proc = subprocess.Popen([sys.executable, "-m", "experiments.sweep", "flow_rate", "--quick", "--modes", "none",
                             "--workers", "2", "--out", str(tmp_path), "--no-progress"], env=ENV,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and proc.poll() is None and not psutil.Process(proc.pid).children():
        time.sleep(0.02)  # the first worker process is being started: the cluster is starting
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=300)
    assert (proc.returncode, err, out) == (143, "experiments.sweep: terminated\n", "")
    assert not (tmp_path / "runs").exists()  # nothing ran
