"""Streamed duration summaries: exact count, sum and extremes; quantiles within the stated bin error."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from radios import durations
from radios.durations import QUANTILE_RELATIVE_ERROR, DurationSummary, bin_low_ns, bin_of


def test_every_duration_falls_in_its_bin_no_wider_than_a_1024th_of_its_start():
    values = np.concatenate([np.arange(5000), 2 ** np.arange(11, 52), 2 ** np.arange(11, 52) - 1,
                             np.random.default_rng(0).integers(0, 10 ** 12, 10_000)])
    low, width = bin_low_ns(bin_of(values))
    assert ((low <= values) & (values < low + width)).all()
    assert (width <= np.maximum(1, low / durations.SUB_BINS)).all()
    assert np.array_equal(width[values < durations.SUB_BINS], np.ones(durations.SUB_BINS))  # exact below 1 us


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(0, 5 * 10 ** 9), min_size=1, max_size=400), st.integers(1, 5),
       st.sampled_from([0.0, 0.05, 0.5, 0.95, 1.0]))
def test_quantiles_are_numpys_within_the_bin_error_and_the_totals_exact(values, chunks, q):
    exact = np.array(values, dtype=np.int64)
    summary = DurationSummary()
    for part in np.array_split(exact, chunks):
        summary.add(part)
    assert (summary.count, summary.sum_ns) == (exact.size, int(exact.sum()))
    assert (summary.min_ns, summary.max_ns) == (exact.min(), exact.max())
    rank = (exact.size - 1) * q
    larger = np.sort(exact)[min(int(np.ceil(rank)), exact.size - 1)]
    assert abs(summary.quantile_ns(q) - np.percentile(exact, 100 * q)) <= QUANTILE_RELATIVE_ERROR * larger + 0.5


def test_the_record_figures_in_ms_and_an_empty_summary(monkeypatch):
    monkeypatch.setattr(durations, "_FOLD_VALUES", 3)  # binned in several folds
    summary = DurationSummary.of(np.array([1_000_000, 2_000_000, 3_000_000, 4_000_000]))
    figures = summary.summary_ms()
    assert figures["count"] == 4 and figures["mean_ms"] == 2.5
    assert abs(figures["p50_ms"] - 2.5) <= 2.5 * QUANTILE_RELATIVE_ERROR
    assert abs(figures["p95_ms"] - 3.85) <= 4 * QUANTILE_RELATIVE_ERROR
    empty = DurationSummary().summary_ms()
    assert empty["count"] == 0 and all(np.isnan(empty[k]) for k in ("mean_ms", "p50_ms", "p95_ms"))
