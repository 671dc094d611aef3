"""A run read at several times gives, at each, exactly the result of a run of that length."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

from cosim.appconfig import mode_preset
from cosim.kernel import KernelConfig
from cosim.runconfig import RunConfig
from cosim.safety import SafetyConfig
from cosim.simulation import run, run_to
from scenarios.merge import MergeConfig

TIMES_S = (15.0, 30.0)


def _config(mode: str, sim_time_s: float) -> RunConfig:
    comm, app = mode_preset(mode)
    return RunConfig(traffic=MergeConfig(flow_rate_veh_h=1400.0), kernel=KernelConfig(sim_time_s=sim_time_s),
                     seed=3, comm=comm, app=replace(app, safety=SafetyConfig(mode="informed")))


def _record(result) -> str:
    """The run's JSON record but its timings (as JSON, so that NaNs compare equal)."""
    record = result.to_record()
    for timing in ("wall_s", "real_time_factor"):
        record.pop(timing)
    return json.dumps(record, sort_keys=True)


@pytest.mark.parametrize("mode", ["v2x", "v2n"])
def test_the_result_read_at_a_time_is_that_of_a_run_of_that_length(mode, scenario_cache):
    read = run_to(_config(mode, TIMES_S[-1]), TIMES_S, cache_dir=scenario_cache)
    alone = [run(_config(mode, t), cache_dir=scenario_cache) for t in TIMES_S]
    assert [r.sim_time_s for r in read] == list(TIMES_S)
    assert read[0].metrics["sent"]["80211p" if mode == "v2x" else "lte_push"] > 0  # the radios did work
    assert read[0].departed < read[1].departed  # and the second time is not the first again
    for got, expected in zip(read, alone, strict=True):
        assert _record(got) == _record(expected)


def test_times_must_be_whole_steps_ending_at_the_run_s_end(scenario_cache):
    for times in ((), (10.0,), (15.05, 30.0), (0.0, 30.0)):
        with pytest.raises(ValueError, match="times_s must be whole SUMO steps"):
            run_to(_config("none", 30.0), times, cache_dir=scenario_cache)
