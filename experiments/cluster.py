"""The Dask cluster a sweep runs on: a LocalCluster that listens on loopback only, or an existing scheduler.

Dask's scheduler always starts an HTTP server (distributed's `Scheduler.__init__` calls `start_http_server`
whatever `dashboard` says; with no address it takes 8787) and every worker one too, answering `/health`,
`/metrics` and `/info` to anyone who reaches them. The local cluster gives both no routes and puts the
scheduler's on a free loopback port, so nothing listens beyond 127.0.0.1 and nothing on 8787: what is left is
a loopback socket that answers 404. Whoever reaches a scheduler runs code as its user (the client unpickles
what workers send), so a scheduler of other hosts is reached over TLS (`--scheduler tls://HOST:8786`, Dask's
`Security` from its config: `TLS_SETTINGS`), and a plain `tcp://` one beyond loopback gets a warning.

SIGTERM while the cluster starts is held until it is up (interrupting Dask half-way through its start prints its
tracebacks), then the cluster is closed quietly and the sweep ends with one line. SIGINT is ignored for those
seconds (the workers must start with it ignored, and a process cannot both ignore and notice it); from then
on Ctrl-C is one line.
"""

from __future__ import annotations

import logging
import signal
import sys
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from experiments.cli import Terminated, UsageError

#: The local cluster's Dask settings: no routes for the HTTP servers Dask starts anyway, and a run whose worker
#: dies (SIGKILL, the OOM killer) is tried once more on a fresh worker, then given up (KilledWorker: the sweep
#: records it as failed with that error; Dask's default tries 3 times more).
LOCAL_CONFIG = {"distributed.scheduler.http.routes": [], "distributed.worker.http.routes": [],
                "distributed.scheduler.allowed-failures": 1}
#: Where the local scheduler's HTTP server listens: a free port on loopback, never 8787.
LOCAL_HTTP_ADDRESS = "127.0.0.1:0"


@contextmanager
def _held_interrupts() -> Iterator[list[int]]:
    """Hold SIGTERM for the block (yields the list it is appended to if it arrives, to act on after) and ignore
    SIGINT: the worker processes started in the block inherit the ignored SIGINT (exec keeps SIG_IGN, not a
    handler, nor a blocked mask, which multiprocessing's spawn clears), so they never see the terminal's Ctrl-C
    and the client cancels their runs. SIGTERM, which batch schedulers send to the sweep, keeps its default in
    the workers."""
    arrived: list[int] = []
    previous_int = signal.signal(signal.SIGINT, signal.SIG_IGN)
    previous_term = signal.signal(signal.SIGTERM, lambda signum, _frame: arrived.append(signum))
    try:
        yield arrived
    finally:
        signal.signal(signal.SIGINT, previous_int)
        signal.signal(signal.SIGTERM, previous_term)


def _quiet_close(*closables: Any) -> None:
    """Close a client and its cluster without Dask's logging of the runs it cancels."""
    logging.getLogger("distributed").setLevel(logging.CRITICAL)
    for closable in closables:
        closable.close()


def local_client(workers: int) -> Any:
    """A client of a fresh LocalCluster of `workers` single-threaded process workers, on loopback only."""
    import dask
    from distributed import Client, LocalCluster

    with _held_interrupts() as arrived:
        with dask.config.set(LOCAL_CONFIG), warnings.catch_warnings():
            warnings.filterwarnings("ignore", "Port 8787 is already in use", UserWarning)
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                                   silence_logs=logging.ERROR, dashboard_address=LOCAL_HTTP_ADDRESS)
        client = Client(cluster)
    if arrived:
        _quiet_close(client, cluster)
        raise Terminated
    return client


#: The Dask settings (environment form; a ~/.config/dask YAML file works too) a `tls://` scheduler needs.
TLS_SETTINGS = {"tls_ca_file": "DASK_DISTRIBUTED__COMM__TLS__CA_FILE",
                "tls_client_cert": "DASK_DISTRIBUTED__COMM__TLS__CLIENT__CERT",
                "tls_client_key": "DASK_DISTRIBUTED__COMM__TLS__CLIENT__KEY"}


def remote_client(scheduler: str, prog: str = "experiments.sweep") -> Any:
    """A client of the scheduler at `scheduler`: over TLS with Dask's `Security` from its config for `tls://`
    (UsageError naming what is missing), with a one-line warning for plain `tcp://` beyond loopback."""
    from distributed import Client
    from distributed.security import Security

    security = Security()  # (from Dask's config: the environment's DASK_DISTRIBUTED__COMM__TLS__* or YAML)
    if scheduler.startswith("tls://"):
        missing = [env for field, env in TLS_SETTINGS.items() if not getattr(security, field)]
        if missing:
            raise UsageError(f"argument --scheduler: {scheduler!r} needs Dask's TLS settings: set {', '.join(missing)}")
    elif not scheduler.removeprefix("tcp://").startswith(("127.", "localhost", "[::1]")):
        print(f"{prog}: warning: {scheduler} is neither encrypted nor authenticated: whoever reaches it runs code as "
              "you (use tls://)", file=sys.stderr)
    try:
        return Client(scheduler, timeout="5s", security=security)
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise UsageError(f"argument --scheduler: {scheduler!r} is unreachable ({exc})") from None


def connect(scheduler: str | None, workers: int) -> Any:
    """A Dask client: a fresh local cluster, or the cluster at `scheduler` (one-line error if unreachable)."""
    return local_client(workers) if scheduler is None else remote_client(scheduler)
