"""The machine and the libraries a run ran on, stored with its record (`platform`).

A seed gives the same record bit for bit on one machine. Across machines it may not: numpy dispatches
float64 functions such as `log10` and `exp` to the SIMD code the CPU has (on AVX-512 CPUs Intel's SVML,
whose last bit differs from the C library's: numpy issue #23523), and one reception decided on that bit
changes the rest of the run. Measured here: the Fig. 6 records of modes none, V2N and oracle made on
another machine of this workplace are reproduced exactly, a V2X one differs from 61 s of simulated time on.
"""

from __future__ import annotations

import platform
from functools import cache
from importlib import metadata

import numpy as np


def _version(distribution: str) -> str:
    try:
        return metadata.version(distribution)
    except metadata.PackageNotFoundError:
        return "unknown"


def _cpu_model() -> str:
    """The CPU's model name (Linux's /proc/cpuinfo), else what `platform` knows."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as info:
            for line in info:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _numpy_simd() -> str:
    """The SIMD targets numpy dispatches to on this CPU (beyond its baseline), as `numpy.show_runtime`
    lists them under "found"."""
    try:
        from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    except ImportError:
        try:  # numpy 1.x
            from numpy.core._multiarray_umath import __cpu_dispatch__, __cpu_features__
        except ImportError:
            return "unknown"
    return ",".join(f for f in __cpu_dispatch__ if __cpu_features__.get(f)) or "baseline"


@cache
def machine() -> dict[str, str]:
    """CPU, numpy's SIMD targets, and the versions of Python, numpy, libsumo and SimPy."""
    return {"cpu": _cpu_model(), "numpy_simd": _numpy_simd(), "python": platform.python_version(),
            "numpy": np.__version__, "libsumo": _version("libsumo"), "simpy": _version("simpy")}
