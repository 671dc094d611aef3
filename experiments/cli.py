"""Shared command-line plumbing: one-line errors and exit status 2 for bad input."""

from __future__ import annotations

import argparse
import math
import signal
import sys
import threading
from collections.abc import Callable, Sequence

from radios.config import ConfigError

USAGE_ERROR = 2
INTERRUPTED = 130  # 128 + SIGINT, as a shell reports Ctrl-C
TERMINATED = 143  # 128 + SIGTERM


class UsageError(Exception):
    """Bad input found by a command line; reported as one line with exit status 2."""


class Terminated(KeyboardInterrupt):
    """SIGTERM (what batch schedulers send at a time limit), raised where Ctrl-C would be, so the same
    clean-up runs: a sweep cancels its runs and closes its workers, finished records stay on disk."""


def _raise_terminated(_signum: int, _frame: object) -> None:
    raise Terminated


class ArgumentParser(argparse.ArgumentParser):
    """argparse with a single-line error message instead of usage + error."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(message)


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


def run_cli(prog: str, main: Callable[[Sequence[str] | None], int], argv: Sequence[str] | None = None) -> int:
    """Run `main`, turning bad input (usage, ConfigError) into one stderr line and exit status 2, and an
    interrupt (Ctrl-C) or SIGTERM into one line and status 130 or 143."""
    in_main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _raise_terminated) if in_main_thread else None
    try:
        return main(argv)
    except (UsageError, ConfigError) as exc:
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
