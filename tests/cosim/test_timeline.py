"""The run's timeline: per-second columns, and the before / during / after means of an outage."""

from __future__ import annotations

import math

from cosim.appconfig import mode_preset
from cosim.kernel import KernelConfig
from cosim.runconfig import RunConfig
from cosim.simulation import run
from cosim.timeline import CONNECTIVITY, around


def test_before_during_and_after_are_means_over_windows_as_long_as_the_outage() -> None:
    timeline = {"t_s": list(range(10)), "c": [1.0, None, 3.0, 0.0, 0.0, 5.0, 7.0, 9.0, None, None]}
    assert around(timeline, "c", 3.0, 5.0) == (3.0, 0.0, 6.0)  # seconds (1, 3], (3, 5], (5, 7]; None left out
    before, during, after = around(timeline, "c", 8.0, 10.0)
    assert before == 8.0 and math.isnan(during) and math.isnan(after)


def test_a_run_has_one_value_per_second_of_every_column_and_the_same_seed_gives_the_same(scenario_cache) -> None:
    comm, app = mode_preset("v2x")
    config = RunConfig(kernel=KernelConfig(sim_time_s=12.0), seed=2, comm=comm, app=app)
    first, second = (run(config, cache_dir=scenario_cache).timeline for _ in range(2))
    assert first == second
    assert sorted(first) == sorted(["t_s", "merge_gap_known_share", *(f"connectivity_{c}" for c in CONNECTIVITY)])
    assert first["t_s"] == list(range(12)) and all(len(v) == 12 for v in first.values())
    assert all(v is None or 0.0 <= v <= 1.0 for k, v in first.items() if k != "t_s" for v in v)
    assert any(v is not None and v > 0 for v in first["connectivity_any"])
