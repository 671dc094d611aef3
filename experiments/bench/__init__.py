"""Benchmarks: `python -m experiments.bench NAME`; each NAME is a module here with a `main(argv)`."""

from __future__ import annotations

import pkgutil
import statistics
import time
from collections.abc import Callable

#: Upper bounds of the benchmarks' options (their lower bounds are in their parsers): a day simulated, ten
#: thousand UEs or vehicles, 1 MB messages, a thousand repeats.
MAX_BENCH_S = 86_400.0
MAX_UES = 10_000
MAX_BYTES = 1_000_000
MAX_REPEATS = 1_000


def names() -> list[str]:
    """The available benchmarks: every module of this package."""
    return sorted(m.name for m in pkgutil.iter_modules(__path__) if not m.name.startswith("_"))


def median_wall_s(fn: Callable[[], object], repeats: int) -> tuple[float, list[float]]:
    """Run `fn` `repeats` times; return the median wall time in seconds and all the samples."""
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - start)
    return statistics.median(samples), samples
