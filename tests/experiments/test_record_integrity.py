"""Records are trusted only when whole: a new record without its checksum, a non-finite or mistyped number under
a recomputed checksum are refused; a failed record is reported in the summary line and run again on
--retry-failed."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from dataclasses import asdict, replace
from pathlib import Path

import pytest

import experiments.sweep as sweep_module
from experiments.record_check import record_problem
from experiments.records import CHECKSUM, content_checksum, write_record
from experiments.study import STUDY
from experiments.sweep import aggregate, failed_note, run_sweep
from experiments.sweeps import QUICK_SIM_TIME_S, SWEEPS, plan

REPO = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": str(REPO)}
SPEC = plan(SWEEPS["flow_rate"], seeds=1, modes=("none",), fedavgs=("scalars",), values=(1000.0,),
            sim_time_s=20.0)[0]


@pytest.fixture(scope="module")
def genuine(client, tmp_path_factory) -> dict:
    out = tmp_path_factory.mktemp("genuine")
    assert run_sweep([SPEC], out, client, progress=False) == (1, [])
    return json.loads(sweep_module.record_path(out, SPEC).read_text())


def _resealed(record: dict, **changes) -> dict:
    """`record` with `changes` and its checksum recomputed (what a careful forger would do)."""
    changed = {k: v for k, v in {**record, **changes}.items() if k != CHECKSUM}
    return {**changed, CHECKSUM: content_checksum(changed)}


def test_a_new_record_whose_checksum_was_stripped_is_refused(genuine):
    assert record_problem(genuine, SPEC) is None
    stripped = {k: v for k, v in genuine.items() if k != CHECKSUM}
    assert record_problem(stripped, SPEC).startswith("no checksum")
    assert record_problem({**stripped, "accidents": genuine["accidents"]}, SPEC).startswith("no checksum")


@pytest.mark.parametrize(("field", "value", "problem"), [
    ("cumulative_reward", math.nan, "not a finite number"), ("cumulative_reward", math.inf, "not a finite number"),
    ("cumulative_reward", True, "not a finite number"), ("cumulative_reward", "12.5", "not a finite number"),
    ("merge_gap_known_share", 1.5, "not a share"), ("safety_override_share", math.nan, "not a share"),
    ("learners", 2.0, "not a count")])
def test_a_non_finite_or_mistyped_metric_under_a_recomputed_checksum_is_refused(genuine, field, value, problem):
    forged = _resealed(genuine, metrics={**genuine["metrics"], field: value})
    assert problem in record_problem(json.loads(json.dumps(forged)), SPEC)


@pytest.mark.parametrize(("changes", "problem"), [
    ({"wall_s": math.inf}, "not a time"), ({"departed": "7"}, "not a count"), ({"arrived": -1}, "not a count"),
    ({"traffic": {"mean_speed_m_s": math.nan}}, "traffic"), ({"accidents_by_cause": {"car_following": 0.5}}, "cause")])
def test_other_numbers_of_the_table_are_typed_and_finite(genuine, changes, problem):
    assert problem in record_problem(_resealed(genuine, **changes), SPEC)


def test_a_failed_stub_is_kept_reported_and_run_again_under_retry_failed(tmp_path, client, genuine):
    path = sweep_module.record_path(tmp_path, SPEC)
    stub = {"status": "failed", "spec": asdict(SPEC), "seed": SPEC.seed, "error": "RuntimeError: worker lost"}
    write_record(path, stub)
    table = aggregate([SPEC], tmp_path)
    assert table["status"].tolist() == ["failed"] and "--retry-failed" in failed_note(table, retried=False)
    assert run_sweep([SPEC], tmp_path, client, progress=False) == (0, [])  # not redone unless asked
    assert run_sweep([SPEC], tmp_path, client, retry_failed=True, progress=False) == (1, [])
    redone = json.loads(path.read_text())
    assert record_problem(redone, SPEC) is None and redone["accidents"] == genuine["accidents"]
    assert failed_note(aggregate([SPEC], tmp_path), retried=True) == ""


def test_an_unsealed_failed_stub_is_invalid_not_kept(genuine):
    stub = {"status": "failed", "spec": genuine["spec"], "seed": genuine["seed"], "error": "x"}
    assert record_problem(stub, SPEC).startswith("no checksum")


def test_the_sweeps_summary_line_counts_failed_records_and_names_retry_failed(tmp_path):
    spec = replace(plan(SWEEPS["flow_rate"], seeds=1, modes=("none",), fedavgs=("scalars",), values=(1000.0,),
                        sim_time_s=QUICK_SIM_TIME_S, prior="none", safety=STUDY.layer.label, reward=STUDY.reward,
                        decision_s=STUDY.decision_s, credit=STUDY.credit, freshness_s=STUDY.freshness_s(0.1),
                        relay_to_server=STUDY.relay_to_server)[0], sweep="flow_rate-quick")
    write_record(sweep_module.record_path(tmp_path, spec), {"status": "failed", "spec": asdict(spec),
                                                            "seed": spec.seed, "error": "RuntimeError: lost"})
    done = subprocess.run([sys.executable, "-m", "experiments.sweep", "flow_rate", "--quick", "--modes", "none",
                           "--values", "1000", "--seeds", "1", "--workers", "1", "--prior", "none", "--out",
                           str(tmp_path), "--no-progress"], capture_output=True, text=True, env=ENV, cwd=REPO,
                          timeout=600, check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("flow_rate-quick: 0/1 runs ok, 1 failed (run them again with --retry-failed) ->")
