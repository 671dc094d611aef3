"""Dispatch `python -m experiments.bench NAME [options]` to experiments.bench.NAME.main."""

from __future__ import annotations

import importlib
import sys

from experiments.bench import names
from experiments.cli import UsageError, run_cli


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else list(argv)
    available = names()
    if args[:1] in (["-h"], ["--help"]):
        print(f"usage: python -m experiments.bench NAME [options]   (NAME --help for a benchmark's options)\n\n"
              f"benchmarks: {', '.join(available)}")
        return 0
    if not args or args[0] not in available:
        given = args[0] if args else "(none)"
        raise UsageError(f"benchmark {given!r} is unknown: expected one of {', '.join(available)}")
    module = importlib.import_module(f"experiments.bench.{args[0]}")
    return module.main(args[1:])


if __name__ == "__main__":
    sys.exit(run_cli("experiments.bench", main))
