"""One SeedSequence per run, spawned per named component (ns-3's AssignStreams idea).

Each component's stream is keyed by its name, not by spawn order, so adding a
component never shifts another component's random numbers.
"""

from __future__ import annotations

import zlib

import numpy as np


def component_seed(run_seed: int, component: str) -> np.random.SeedSequence:
    """The SeedSequence of `component` (e.g. "traffic", "ieee80211p", "agents") in run `run_seed`."""
    return np.random.SeedSequence(entropy=run_seed, spawn_key=(zlib.crc32(component.encode()),))


def component_rng(run_seed: int, component: str) -> np.random.Generator:
    """A fresh Generator for `component` in run `run_seed`."""
    return np.random.default_rng(component_seed(run_seed, component))


def sumo_seed(run_seed: int) -> int:
    """SUMO's own --seed (traffic randomness: Poisson departures, driver imperfection)."""
    return int(component_seed(run_seed, "traffic").generate_state(1, np.uint32)[0] & 0x7FFFFFFF)
