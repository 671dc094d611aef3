"""`python -m experiments.sweep`: quick sweeps end to end, resuming after a kill, failures, worker count."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import pandas as pd
import pytest
from distributed import Client

import experiments.sweep as sweep_module
from experiments.sweep import aggregate, run_sweep
from experiments.sweeps import SWEEPS, RunSpec, plan

REPO = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": str(REPO)}


def _sweep(*args: str, out: Path, **kwargs) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "experiments.sweep", *args, "--out", str(out), "--no-progress"],
                          capture_output=True, text=True, env=ENV, timeout=900, check=False, **kwargs)


def _records(out: Path, sweep: str) -> dict[str, dict]:
    return {p.name: json.loads(p.read_text()) for p in (out / "runs" / sweep).glob("*.json")}


def test_quick_sweep_writes_one_row_per_run_and_the_figure(tmp_path):
    done = _sweep("flow_rate", "--quick", "--modes", "none,v2x", "--values", "1000,1800", "--workers", "2",
                  out=tmp_path)
    assert done.returncode == 0, done.stderr
    table = pd.read_csv(tmp_path / "flow_rate-quick.csv")
    assert len(table) == 8
    assert set(map(tuple, table[["mode", "x", "seed_index"]].to_numpy().tolist())) == {
        (m, x, i) for m in ("none", "v2x") for x in (1000.0, 1800.0) for i in (0, 1)}
    assert (table["status"] == "ok").all() and (table["sim_time_s"] == 60).all()
    # every accident is placed on one section of the road
    assert table["accidents"].sum() > 0
    assert table[list(sweep_module.SECTION_COLUMNS)].sum(axis=1).tolist() == table["accidents"].tolist()
    # ...and has a cause; the default safety layer is `informed`, and throughput is reported beside it
    assert table[list(sweep_module.CAUSE_COLUMNS)].sum(axis=1).tolist() == table["accidents"].tolist()
    assert (table["safety"] == "informed").all()
    assert (table["accidents_per_1000_departed"] == 1000 * table["accidents"] / table["departed"]).all()
    assert (table["mean_speed_m_s"] > 0).all() and (table["insertion_backlog"] >= 0).all()
    assert (tmp_path / "fig5_flow_rate-quick.png").stat().st_size > 10_000
    # the seeds pair the modes: same traffic for none and v2x at one (x, seed index)
    assert table.groupby(["x", "seed_index"])["seed"].nunique().eq(1).all()


def test_a_killed_sweep_resumes_with_one_record_per_run_and_the_same_numbers(tmp_path):
    args = ["flow_rate", "--quick", "--modes", "none,oracle", "--values", "1000,1200,1400,1600", "--workers", "2",
            "--out", str(tmp_path), "--no-progress"]
    proc = subprocess.Popen([sys.executable, "-m", "experiments.sweep", *args], env=ENV, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 300
    runs = tmp_path / "runs" / "flow_rate-quick"
    while time.monotonic() < deadline and len(list(runs.glob("*.json"))) < 4:
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    before = _records(tmp_path, "flow_rate-quick")
    assert 4 <= len(before) < 16
    again = subprocess.run([sys.executable, "-m", "experiments.sweep", *args], env=ENV, capture_output=True,
                           text=True, timeout=900, check=False)
    assert again.returncode == 0, again.stderr
    after = _records(tmp_path, "flow_rate-quick")
    assert len(after) == 16 and len(pd.read_csv(tmp_path / "flow_rate-quick.csv")) == 16
    for name, record in before.items():
        assert after[name] == record  # finished runs were kept, not redone


def test_a_run_that_raises_is_recorded_as_failed_and_the_rest_complete(tmp_path, monkeypatch):
    specs = plan(SWEEPS["flow_rate"], seeds=2, modes=("none",), fedavgs=("scalars",), values=(1000.0,),
                 sim_time_s=20.0)
    real_run = sweep_module.run

    def flaky(config):
        if config.seed == specs[0].seed:
            raise RuntimeError("injected fault")
        return real_run(config)

    monkeypatch.setattr(sweep_module, "run", flaky)
    with Client(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=None) as client:
        done, failed = run_sweep(specs, tmp_path, client, progress=False)
        assert done == 2 and [s.key for s, _ in failed] == [specs[0].key] and "injected fault" in failed[0][1]
        table = aggregate(specs, tmp_path)
        assert table["status"].tolist() == ["failed", "ok"]
        done, failed = run_sweep(specs, tmp_path, client, progress=False)  # failed runs are not redone...
        assert done == 0
        monkeypatch.setattr(sweep_module, "run", real_run)
        done, failed = run_sweep(specs, tmp_path, client, retry_failed=True, progress=False)  # ...unless asked
        assert done == 1 and not failed
        assert aggregate(specs, tmp_path)["status"].tolist() == ["ok", "ok"]


def test_worker_count_does_not_change_results(tmp_path):
    tables = []
    for workers in ("1", "2"):
        out = tmp_path / workers
        done = _sweep("departure_speed", "--quick", "--modes", "none,oracle", "--values", "10", "--workers", workers,
                      out=out)
        assert done.returncode == 0, done.stderr
        tables.append(pd.read_csv(out / "departure_speed-quick.csv").drop(columns=["wall_s"]))
    pd.testing.assert_frame_equal(tables[0], tables[1])


@pytest.mark.parametrize(("args", "names"), [
    (["fig9"], "fig9"), (["flow_rate", "--seeds", "0"], "--seeds"), (["flow_rate", "--modes", "v2v"], "modes"),
    (["flow_rate", "--scheduler", "tcp://127.0.0.1:9"], "--scheduler"), (["flow_rate", "--values", "x"], "--values"),
    (["departure_speed", "--values", "25"], "departure_speed"),
])
def test_bad_input_is_one_line_exit_2_and_writes_nothing(tmp_path, args, names):
    out = tmp_path / "out"
    done = _sweep(*args, out=out)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and names in lines[0] and "Traceback" not in done.stderr
    assert not out.exists()


def test_the_table_keeps_runs_of_the_sweep_that_an_earlier_command_added(tmp_path):
    from experiments.records import write_json_atomic

    def record(spec):
        return {"status": "ok", "spec": sweep_module.asdict(spec), "seed": spec.seed, "accidents": spec.seed_index}

    scalars = plan(SWEEPS["reward"], seeds=2, modes=("v2x",), fedavgs=("scalars",))
    qtable = plan(SWEEPS["reward"], seeds=2, modes=("v2x",), fedavgs=("qtable",))
    for spec in scalars + qtable:
        write_json_atomic(sweep_module.record_path(tmp_path, spec), record(spec))
    (tmp_path / "runs" / "reward" / "notes.json").write_text("[]")  # not a run record: ignored
    table = aggregate(scalars, tmp_path)  # the default command asks for the scalars runs only
    assert table["fedavg"].tolist() == ["qtable", "qtable", "scalars", "scalars"]  # one fixed order
    assert table["accidents"].tolist() == [0, 1, 0, 1]
    assert (table.attrs["planned_ok"], table.attrs["others"]) == (2, 2)
    first_csv = (tmp_path / "reward.csv").read_bytes()
    again = aggregate(scalars + qtable, tmp_path)  # the same runs asked for another way: the same CSV
    assert again.equals(table) and (tmp_path / "reward.csv").read_bytes() == first_csv


def test_runs_are_submitted_longest_first():
    specs = plan(SWEEPS["sim_time"], seeds=1, modes=("none", "v2x"), fedavgs=("scalars", "qtable"),
                 values=(300.0, 600.0))
    order = [(s.mode, s.fedavg, s.sim_time_s) for s in sorted(specs, key=sweep_module.expected_cost, reverse=True)]
    assert order[0] == ("v2x", "qtable", 600.0) and order[-1] == ("none", "none", 300.0)
    assert order.index(("v2x", "scalars", 600.0)) < order.index(("none", "none", 600.0))


def test_records_made_before_the_safety_layer_are_off_runs_under_their_old_keys():
    path = REPO / "results" / "runs" / "flow_rate" / "v2x_scalars_x1400_t300_seed0.json"
    spec = RunSpec(**json.loads(path.read_text())["spec"])
    assert spec.safety == "off" and spec.key == path.stem
    assert spec.run_config().app.safety.mode == "off"
    informed = replace(spec, safety="informed")
    assert informed.key == "v2x_scalars_informed_x1400_t300_seed0"
    assert informed.run_config().app.safety.mode == "informed"
