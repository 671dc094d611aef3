"""Outputs written whole or not at all: each file goes to a temporary beside it, is fsynced and renamed over
the old one (POSIX rename(2) is atomic within a folder), so a reader, or the next command after a kill or a
full disk, sees the old file or the whole new one, never a part, and a failed write keeps the old file.

Records, sweep tables, figures, models with their sidecars and digest files are all written through here.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from pathlib import Path
from typing import IO, Any


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


class _Staged:
    """One temporary file beside `path`, with the permissions a new file at `path` would get (mkstemp's are
    0600) as the process umask leaves them."""

    def __init__(self, path: Path, binary: bool) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        self.path, self.tmp = path, Path(tmp)
        try:
            os.fchmod(fd, 0o666 & ~_umask())
            self.file: IO[Any] = os.fdopen(fd, "wb") if binary else os.fdopen(fd, "w", encoding="utf-8", newline="")
        except BaseException:
            os.close(fd)
            self.tmp.unlink(missing_ok=True)
            raise

    def sync(self) -> None:
        """Flush and fsync the content, so that the rename never publishes a file the disk does not hold."""
        self.file.flush()
        os.fsync(self.file.fileno())
        self.file.close()

    def commit(self) -> None:
        os.replace(self.tmp, self.path)
        folder = os.open(self.path.parent, os.O_RDONLY)
        try:  # the rename itself survives a crash once the folder is synced
            os.fsync(folder)
        finally:
            os.close(folder)

    def discard(self) -> None:
        try:
            self.file.close()
        except OSError:  # (the flush of what the failed write left in the buffer fails the same way)
            pass
        finally:
            self.tmp.unlink(missing_ok=True)


@contextmanager
def atomic_files(*paths: Path, binary: bool = True) -> Iterator[list[IO[Any]]]:
    """Files to write `paths` through: every one is written and synced first, then each is renamed over its
    path in the order given (a sidecar last, so that whenever it is in place the file it vouches for is
    too); on any error nothing is renamed and the temporaries are removed."""
    staged: list[_Staged] = []
    with ExitStack() as undo:
        undo.callback(lambda: [s.discard() for s in staged if s.tmp.exists()])
        for path in paths:
            staged.append(_Staged(Path(path), binary))
        yield [s.file for s in staged]
        for s in staged:
            s.sync()
        for s in staged:
            s.commit()


@contextmanager
def atomic_file(path: Path, *, binary: bool = False) -> Iterator[IO[Any]]:
    """One file to write `path` through (`atomic_files`): text (UTF-8) unless `binary`."""
    with atomic_files(path, binary=binary) as (file,):
        yield file


def write_bytes_atomic(path: Path, content: bytes) -> None:
    with atomic_file(path, binary=True) as file:
        file.write(content)


def write_text_atomic(path: Path, text: str) -> None:
    with atomic_file(path) as file:
        file.write(text)
