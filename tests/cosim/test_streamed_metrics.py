"""A run's streamed metrics against the exact figures: every summary against the samples it was given, and the
push and pull rows retired as the run goes against the whole tables of the same run kept to its end."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from cosim.accounting import value_counts
from cosim.appconfig import mode_preset
from cosim.kernel import KernelConfig
from cosim.runconfig import RunConfig
from cosim.simulation import assemble
from cosim.technologies import v2n_tally
from radios.durations import QUANTILE_RELATIVE_ERROR, DurationSummary
from radios.outcomes import Outcome
from radios.units import NS_PER_MS, s_to_ns

_CONFIG = RunConfig(kernel=KernelConfig(sim_time_s=40.0), seed=3, comm=replace(
    mode_preset("v2x")[0], relay_server=replace(mode_preset("v2x")[0].relay_server, outages_s=((20.0, 25.0),))),
    app=mode_preset("v2x")[1])


def _run(cache, monkeypatch: pytest.MonkeyPatch, retire_after_rows: int, keep_samples: bool):
    """The run's simulation (ended) and its metrics; with `keep_samples`, every summary keeps what it got and
    every summary read is noted as (samples, count, sum_ns, figures)."""
    reads: list[tuple[np.ndarray, int, int, dict[str, float]]] = []
    if keep_samples:
        add, summary_ms = DurationSummary.add, DurationSummary.summary_ms

        def keeping_add(self: DurationSummary, values_ns: np.ndarray) -> None:
            self.__dict__.setdefault("kept", []).append(np.asarray(values_ns, dtype=np.int64).ravel().copy())
            add(self, values_ns)

        def noting_summary_ms(self: DurationSummary) -> dict[str, float]:
            figures = summary_ms(self)
            kept = np.concatenate([np.empty(0, np.int64), *self.__dict__.get("kept", [])])
            reads.append((kept, self.count, self.sum_ns, figures))
            return figures

        monkeypatch.setattr(DurationSummary, "add", keeping_add)
        monkeypatch.setattr(DurationSummary, "summary_ms", noting_summary_ms)
    monkeypatch.setattr(v2n_tally, "RETIRE_AFTER_ROWS", retire_after_rows)
    simulation = assemble(_CONFIG, cache_dir=cache)
    simulation.kernel.run()
    return simulation, reads


@pytest.fixture(scope="module")
def streamed(scenario_cache):
    with pytest.MonkeyPatch.context() as monkeypatch:
        simulation, reads = _run(scenario_cache, monkeypatch, 64, keep_samples=True)  # retired every few updates
        v2n = simulation.app.channel.technology("lte").v2n
        assert v2n.pushes.first_row > 10 * 64 and v2n.pulls.first_row > 10 * 64
        return simulation.result(0.0).metrics, reads


def test_every_summary_counts_and_sums_exactly_and_its_quantiles_are_within_the_bin_error(streamed):
    _, reads = streamed
    assert sum(1 for kept, *_ in reads if kept.size) >= 8  # latency by path, ages, MAC access, uplink, pulls
    for kept, count, sum_ns, figures in reads:
        assert (count, sum_ns, figures["count"]) == (kept.size, int(kept.sum()), kept.size)
        if not kept.size:
            continue
        assert figures["mean_ms"] == pytest.approx(kept.mean() / NS_PER_MS, rel=1e-12)
        ordered = np.sort(kept)
        for name, q in (("p50_ms", 0.5), ("p95_ms", 0.95)):
            larger = ordered[int(np.ceil((kept.size - 1) * q))]
            error_ms = (QUANTILE_RELATIVE_ERROR * larger + 0.5) / NS_PER_MS
            assert abs(figures[name] - np.percentile(kept, 100 * q) / NS_PER_MS) <= error_ms


def _fates_of_the_tables(pushes: dict[str, np.ndarray], reached: np.ndarray, now_ns: int) -> dict[str, int]:
    """What became of each stored message, from the whole push table and the messages reached: the record's
    reading before the run streamed it, kept here as the oracle."""
    table = pd.DataFrame(pushes)
    stored = table.loc[table["outcome"] == Outcome.DELIVERED.label, ["node", "push_ns", "server_ns"]]
    stored = stored.sort_values(["node", "server_ns"], kind="stable", ignore_index=True)
    got = pd.DataFrame(reached, columns=["node", "push_ns"]).assign(reached=True)
    was_reached = stored.merge(got, on=["node", "push_ns"], how="left")["reached"].eq(True).to_numpy()
    never = 1 << 62
    replaced = stored.groupby("node")["server_ns"].shift(-1).fillna(never).to_numpy(dtype=np.int64)
    expired = stored["push_ns"].to_numpy() + s_to_ns(1.0)
    restart = np.where(stored["server_ns"].to_numpy() < s_to_ns(20.0), s_to_ns(20.0), never)
    ends = np.vstack([replaced, expired, restart])
    fate = np.where(was_reached, 0, np.where(ends.min(axis=0) > now_ns, 1, 2 + ends.argmin(axis=0)))
    counts = np.bincount(fate, minlength=len(v2n_tally.FATES))
    return {"sent": len(stored), **dict(zip(v2n_tally.FATES, counts.tolist(), strict=True))}


def test_the_retired_rows_read_as_the_whole_tables_of_the_same_run(streamed, scenario_cache):
    metrics, _ = streamed
    with pytest.MonkeyPatch.context() as monkeypatch:
        whole, _ = _run(scenario_cache, monkeypatch, 1 << 40, keep_samples=False)  # nothing retired
        v2n = whole.app.channel.technology("lte").v2n
        assert v2n.pushes.first_row == v2n.pulls.first_row == 0
        pushes, pulls = v2n.push_table(), v2n.pull_table()
        reached = np.concatenate([v2n.deliveries.reached(), np.empty((0, 2), np.int64)])
        unretired = whole.result(0.0).metrics
    assert json.dumps(unretired) == json.dumps(metrics)  # when rows retire changes nothing in the record
    server = metrics["accounting"]["transport"]["relay_server"]
    assert server == _fates_of_the_tables(pushes, reached, s_to_ns(40.0))
    assert server["lost in restart"] > 0 and server["delivered"] > 0
    assert metrics["lte"]["pushes"] == value_counts(pushes["outcome"])
    assert metrics["lte"]["pulls"] == value_counts(pulls["outcome"])
