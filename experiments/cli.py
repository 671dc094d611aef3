"""Shared command-line plumbing: one-line errors and exit status 2 for bad input."""

from __future__ import annotations

import argparse
import errno
import math
import os
import re
import signal
import sys
import tempfile
import threading
from collections.abc import Callable, Sequence
from pathlib import Path

from radios.config import ConfigError

USAGE_ERROR = 2
INTERRUPTED = 130  # 128 + SIGINT, as a shell reports Ctrl-C
TERMINATED = 143  # 128 + SIGTERM
BROKEN_PIPE = 141  # 128 + SIGPIPE, as a shell reports a writer whose reader left


class UsageError(Exception):
    """Bad input found by a command line; reported as one line with exit status 2."""


class Terminated(KeyboardInterrupt):
    """SIGTERM (what batch schedulers send at a time limit), raised where Ctrl-C would be, so the same
    clean-up runs: a sweep cancels its runs and closes its workers, finished records stay on disk."""


def _raise_terminated(_signum: int, _frame: object) -> None:
    raise Terminated


class ArgumentParser(argparse.ArgumentParser):
    """argparse with a single-line error message instead of usage + error."""

    def __init__(self, *args: object, **kwargs: object) -> None:
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]
        # A negative number, a list starting with one (`--shares -0.5,1,0.5`, `--values -5`) or a negative count
        # of update intervals (`--freshness -1t_u`) is an option's value, for its own validator to judge, not an
        # unknown option (argparse takes only "-5" or "-.5").
        self._negative_number_matcher = _NEGATIVE_NUMBERS

    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(message)


_NEGATIVE_NUMBERS = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?(t_u)?([,:].*)?$")


def number(low: float | None = None, high: float | None = None, *, integer: bool = False,
           strict_low: bool = False) -> Callable[[str], float]:
    """An argparse type accepting a finite number in [low, high] (or (low, high] if strict_low)."""
    lo_txt = "" if low is None else (f"> {low:g}" if strict_low else f">= {low:g}")
    hi_txt = "" if high is None else f"<= {high:g}"
    kind = "an integer" if integer else "a number"
    accepted = " and ".join(t for t in (lo_txt, hi_txt) if t)
    accepted = f"{kind} {accepted}".strip()

    def parse(text: str) -> float:
        try:
            value: float = int(text) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {accepted}") from None
        bad = not math.isfinite(value)
        bad |= low is not None and (value <= low if strict_low else value < low)
        bad |= high is not None and value > high
        if bad:
            raise argparse.ArgumentTypeError(f"{text!r} is not {accepted}")
        return value

    parse.__name__ = kind
    return parse


def interval(text: str) -> tuple[float, float]:
    """An argparse type accepting "START:END", in seconds, with 0 <= START < END (an outage, fault injection)."""
    start, colon, end = text.partition(":")
    try:
        pair = (float(start), float(end)) if colon else None
    except ValueError:
        pair = None
    if pair is None or not all(math.isfinite(v) for v in pair):
        raise argparse.ArgumentTypeError(f"{text!r} is not START:END in seconds")
    if pair[0] < 0:
        raise argparse.ArgumentTypeError(f"{text!r} starts before 0 s")
    if pair[1] <= pair[0]:
        raise argparse.ArgumentTypeError(f"{text!r} does not end after it starts (END <= START)")
    return pair


interval.__name__ = "START:END"


def check_intervals(option: str, intervals: Sequence[tuple[float, float]], sim_time_s: float) -> None:
    """UsageError naming `option` if an interval ends after the run (of `sim_time_s` seconds)."""
    for start, end in intervals:
        if end > sim_time_s:
            raise UsageError(f"argument {option}: '{start:g}:{end:g}' ends after the run ({sim_time_s:g} s)")


def check_output(option: str, path: Path) -> None:
    """Fail now, before any work, if a file could not be written at `path` (it is a directory, a folder on
    the way is a file, the folder is not writable); creates nothing (the folders are made when written)."""
    try:
        if path.is_dir():
            raise IsADirectoryError(errno.EISDIR, os.strerror(errno.EISDIR), str(path))
        folder = path.absolute().parent
        while not folder.exists():
            folder = folder.parent
        if not folder.is_dir():
            raise NotADirectoryError(errno.ENOTDIR, os.strerror(errno.ENOTDIR), str(folder))
        fd, probe = tempfile.mkstemp(prefix=".probe-", dir=folder)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise UsageError(f"argument {option}: cannot write {path}: {exc.strerror or exc}") from None


def run_cli(prog: str, main: Callable[[Sequence[str] | None], int], argv: Sequence[str] | None = None) -> int:
    """Run `main`, turning bad input (usage, ConfigError) and a file that cannot be read or written (OSError,
    which names it) into one stderr line and exit status 2, and an interrupt (Ctrl-C) or SIGTERM into one
    line and status 130 or 143; a closed output pipe ends it silently with status 141."""
    in_main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _raise_terminated) if in_main_thread else None
    try:
        return main(argv)
    except BrokenPipeError:  # the reader left (`| head`): stop quietly, as Unix tools do
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # (the exit's flush goes nowhere)
        return BROKEN_PIPE
    except (UsageError, ConfigError, OSError) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return USAGE_ERROR
    except Terminated:
        print(f"{prog}: terminated", file=sys.stderr)
        return TERMINATED
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return INTERRUPTED
    finally:
        if previous is not None:  # (None: not in the main thread, or a handler set outside Python)
            signal.signal(signal.SIGTERM, previous)
