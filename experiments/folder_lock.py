"""One writer per results folder: a sweep holds `<out>/.sweep.lock` while it plans, runs and writes, so a second
sweep into the same folder is refused instead of planning and writing the same runs.

The lock is an advisory `flock(2)` on the file, which the kernel releases when its holder dies however it dies
(SIGKILL, OOM killer); the file names the holder (pid and host) for the message and is emptied on release. A
file still naming a holder whose lock is free was left by a sweep that died: on this host it is taken over with
a one-line notice; one naming another host is refused (not every network filesystem shares flock across hosts),
with what to remove if that sweep is over. A folder the lock made and nothing else was written into is removed
with it, so a sweep refused after the lock (an unreachable --scheduler) leaves nothing behind.
"""

from __future__ import annotations

import fcntl
import json
import os
import socket
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TextIO

from experiments.cli import UsageError

LOCK_NAME = ".sweep.lock"


def _holder(text: str) -> dict[str, object] | None:
    """The pid and host a lock file names (None: empty, or not written by `folder_lock`)."""
    try:
        holder = json.loads(text)
    except ValueError:
        return None
    return holder if isinstance(holder, dict) and {"pid", "host"} <= holder.keys() else None


def _alive(pid: object) -> bool:
    if not isinstance(pid, int) or pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's live process
        return True
    return True


@contextmanager
def folder_lock(folder: Path, option: str, prog: str = "experiments.sweep") -> Iterator[None]:
    """Hold the lock of `folder` (made if missing) for the block; UsageError naming `option`, the folder and the
    holder if another process holds it."""
    made = not folder.exists()
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / LOCK_NAME
    with open(path, "a+", encoding="utf-8") as file:  # (a+: made if missing, never truncated before it is held)
        _take(file, path, option, prog)
        try:
            yield
        finally:
            file.truncate(0)  # free (the file stays: unlinking it would let two holders lock two inodes)
            file.flush()
            if made and os.listdir(folder) == [LOCK_NAME]:  # a sweep that wrote nothing leaves nothing
                path.unlink()
                folder.rmdir()
            fcntl.flock(file, fcntl.LOCK_UN)


def _take(file: TextIO, path: Path, option: str, prog: str) -> None:
    """Lock `file` and write this process into it, or UsageError; a dead holder's lock is taken over."""
    here = socket.gethostname()
    try:
        fcntl.flock(file, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        file.seek(0)
        holder = _holder(file.read()) or {"pid": "?", "host": "?"}
        raise UsageError(f"argument {option}: {path.parent} is in use by another sweep (pid {holder['pid']} on "
                         f"{holder['host']}, lock {path})") from None
    file.seek(0)
    holder = _holder(file.read())
    if holder is not None:
        if holder["host"] != here:
            fcntl.flock(file, fcntl.LOCK_UN)
            raise UsageError(f"argument {option}: {path} names a sweep on {holder['host']} (pid {holder['pid']}): "
                             f"remove it if that sweep is over")
        if _alive(holder["pid"]) and holder["pid"] != os.getpid():
            state = f"pid {holder['pid']} is alive but does not hold it"
        else:
            state = f"pid {holder['pid']} is gone"
        print(f"{prog}: taking over the stale lock {path} ({state})", file=sys.stderr)
    file.truncate(0)
    file.write(json.dumps({"pid": os.getpid(), "host": here}) + "\n")
    file.flush()
    os.fsync(file.fileno())
