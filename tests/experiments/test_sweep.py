"""`python -m experiments.sweep`: quick sweeps end to end, resuming after a kill, failures, worker count, bad
input and corrupt records."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, replace
from pathlib import Path

import pandas as pd
import pytest
from distributed import Client

import experiments.sweep as sweep_module
from cosim.safety import SafetyConfig
from experiments.cli import UsageError, run_cli
from experiments.models import checked_prior, model_path
from experiments.plot import figure_path, safety_path
from experiments.record_check import record_problem, spec_of
from experiments.records import content_checksum
from experiments.study import STUDY
from experiments.sweep import aggregate, run_sweep
from experiments.sweeps import SWEEPS, RunSpec, plan
from radios.config import ConfigError

REPO = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": str(REPO)}


def _sweep(*args: str, out: Path, **kwargs) -> subprocess.CompletedProcess[str]:
    kwargs = {"env": ENV, **kwargs}
    return subprocess.run([sys.executable, "-m", "experiments.sweep", *args, "--out", str(out), "--no-progress"],
                          capture_output=True, text=True, timeout=900, check=False, **kwargs)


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
    # ...and has a cause; the default safety layer is the study's, and throughput is reported beside it
    assert table[list(sweep_module.CAUSE_COLUMNS)].sum(axis=1).tolist() == table["accidents"].tolist()
    assert (table["safety"] == STUDY.layer.label).all() and (table["decision"] == STUDY.decision_label).all()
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
    real_run = sweep_module.run_to

    def flaky(config, times_s):
        if config.seed == specs[0].seed:
            raise RuntimeError("injected fault")
        return real_run(config, times_s)

    monkeypatch.setattr(sweep_module, "run_to", flaky)
    with Client(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=None) as client:
        done, failed = run_sweep(specs, tmp_path, client, progress=False)
        assert done == 2 and [s.key for s, _ in failed] == [specs[0].key] and "injected fault" in failed[0][1]
        table = aggregate(specs, tmp_path)
        assert table["status"].tolist() == ["failed", "ok"]
        done, failed = run_sweep(specs, tmp_path, client, progress=False)  # failed runs are not redone...
        assert done == 0
        monkeypatch.setattr(sweep_module, "run_to", real_run)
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


@pytest.mark.parametrize(("args", "names", "out"), [
    (["fig9"], "fig9", "out"), (["flow_rate", "--seeds", "0"], "--seeds", "out"),
    (["flow_rate", "--modes", "v2v"], "modes", "out"),
    (["flow_rate", "--scheduler", "tcp://127.0.0.1:9"], "--scheduler", "out"),
    (["flow_rate", "--values", "x"], "--values", "out"),
    (["departure_speed", "--values", "25"], "departure_speed", "out"),
    # huge finite values, out of the documented ranges
    (["sim_time", "--values", "1e300"], "sim_time_s", "out"), (["flow_rate", "--values", "1e300"], "flow_rate", "out"),
    (["flow_rate", "--values", "-5,1000"], "flow_rate", "out"), (["flow_rate", "--seeds", "1000001"], "--seeds", "out"),
    (["flow_rate", "--workers", "100000"], "--workers", "out"),
    (["reward", "--values", "5"], "values", "out"),  # the reward sweep has no x to set
    (["flow_rate", "--safety", "strict"], "safety", "out"),
    # outages: START:END seconds within every run of the sweep
    (["flow_rate", "--bs-outage", "5:3"], "--bs-outage", "out"),
    (["flow_rate", "--server-outage", "x:1"], "--server-outage", "out"),
    (["flow_rate", "--server-outage", "-2:1"], "--server-outage", "out"),
    (["flow_rate", "--quick", "--bs-outage", "50:70"], "--bs-outage", "out"),  # quick runs last 60 s
    (["sim_time", "--values", "100,300", "--server-outage", "150:200"], "--server-outage", "out"),
    # an output folder that cannot be written: refused before the cluster starts
    (["flow_rate", "--quick"], "--out", "file"), (["flow_rate", "--quick"], "--out", "file/out"),
])
def test_bad_input_is_one_line_exit_2_and_writes_nothing(tmp_path, monkeypatch, capsys, args, names, out):
    (tmp_path / "file").write_text("")
    (tmp_path / "tmp").mkdir()
    monkeypatch.setenv("COSIM_CACHE", str(tmp_path / "cache"))  # SUMO's files would be made here
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "tmp"))  # and Dask's worker scratch space here
    status = run_cli("experiments.sweep", sweep_module.main, [*args, "--out", str(tmp_path / out), "--no-progress"])
    stdout, stderr = capsys.readouterr()
    assert status == 2 and stdout == ""
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and names in lines[0] and "Traceback" not in stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file", "tmp"]  # no output, no SUMO files
    assert (tmp_path / "file").read_text() == "" and not any((tmp_path / "tmp").iterdir())  # no cluster


def test_every_sweep_s_outputs_are_checked_before_any_runs(tmp_path, capsys):
    (tmp_path / "fig5_flow_rate.png").mkdir()  # the first sweep's figure could not be written
    status = run_cli("experiments.sweep", sweep_module.main, ["all", "--out", str(tmp_path), "--no-progress"])
    assert status == 2
    assert capsys.readouterr().err == (f"experiments.sweep: error: argument --out: cannot write "
                                       f"{tmp_path / 'fig5_flow_rate.png'}: Is a directory\n")
    assert [p.name for p in tmp_path.iterdir()] == ["fig5_flow_rate.png"]


def test_duplicate_values_and_modes_are_one_run_each():
    specs = plan(SWEEPS["flow_rate"], seeds=2, modes=("none", "none", "v2x"), fedavgs=("scalars", "scalars"),
                 values=(1000.0, 1e3, 1200.0))
    keys = [s.key for s in specs]
    assert len(keys) == len(set(keys)) == 2 * 2 * 2
    assert sorted({s.x for s in specs}) == [1000.0, 1200.0]


def _record(spec, accidents: int) -> dict:
    """A record that passes the schema (without running anything)."""
    return {"status": "ok", "spec": sweep_module.asdict(spec), "seed": spec.seed,
            "config": spec.run_config().to_dict(), "loaded": 10, "departed": 9, "arrived": 5,
            "accidents": accidents, "collisions": [{"lane": "ramp_0"}] * accidents,
            "metrics": {"cumulative_reward": 1.0, "learners": 9, "merge_gap_known_share": 0.5}, "wall_s": 0.1}


def test_the_table_keeps_runs_of_the_sweep_that_an_earlier_command_added(tmp_path):
    from experiments.records import write_json_atomic

    def record(spec):
        return _record(spec, accidents=spec.seed_index)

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


def test_outages_are_in_the_key_and_the_radio_runs_only_and_keep_the_fault_free_seed():
    plain = plan(SWEEPS["flow_rate"], seeds=1, modes=("none", "v2x"), fedavgs=("scalars",), values=(1400.0,))
    faulty = plan(SWEEPS["flow_rate"], seeds=1, modes=("none", "v2x"), fedavgs=("scalars",), values=(1400.0,),
                  bs_outages_s=((100.0, 130.0),), server_outages_s=((200.0, 230.0), (250.0, 260.0)))
    assert [s.key for s in faulty] == [f"{s.key}_bs100-130_server200-230_server250-260" for s in plain]
    assert [s.seed for s in faulty] == [s.seed for s in plain]
    assert [s.outages for s in plain] == ["none", "none"]
    none, v2x = (s.run_config() for s in faulty)
    assert none == plain[0].run_config()  # no radios to take down
    assert v2x.comm.lte.base_station_outages_s == ((100.0, 130.0),)
    assert v2x.comm.relay_server.outages_s == ((200.0, 230.0), (250.0, 260.0))
    for spec in faulty:  # read back from a record's JSON, it is the spec that ran
        assert spec_of(json.loads(json.dumps({"spec": asdict(spec)}))) == spec
    for bad in ([[1, 2, 3]], [["a", 2]], 5):  # a corrupt record names no spec
        assert spec_of({"spec": {**asdict(faulty[1]), "bs_outages_s": bad}}) is None
    assert sweep_module.row(faulty[1], {"status": "failed", "error": "x"})["outages"] == faulty[1].outages
    assert figure_path(SWEEPS["flow_rate"], "flow_rate", REPO, {"outages": faulty[1].outages}).name == \
        "fig5_flow_rate-bs100-130_server200-230_server250-260.png"


def test_another_update_interval_is_in_the_key_the_run_the_model_and_the_figure_and_keeps_the_seed():
    plain = plan(SWEEPS["reward"], seeds=1, modes=("v2x",), fedavgs=("scalars",), prior="none")[0]
    slow = plan(SWEEPS["reward"], seeds=1, modes=("v2x",), fedavgs=("scalars",), t_u_s=1.0)[0]
    assert slow.key == f"{plain.key.replace('_informed', '_informed_tu1')}" and slow.seed == plain.seed
    assert slow.run_config().app.t_u_s == 1.0 and plain.run_config().app.t_u_s == 0.1
    assert model_path("v2x", slow.run_config().app).name == "v2x_scalars_informed_capped_tu1.npz"
    assert model_path("v2x", plain.run_config().app).name == "v2x_scalars_informed_capped.npz"
    assert figure_path(SWEEPS["reward"], "reward", REPO, {"t_u_s": 1.0}).name == "reward-tu1.png"
    assert sweep_module.row(slow, {"status": "failed", "error": "x"})["t_u_s"] == 1.0
    assert spec_of(json.loads(json.dumps({"spec": asdict(slow)}))) == slow
    with pytest.raises(ConfigError, match="t_u_s"):
        plan(SWEEPS["reward"], seeds=1, modes=("v2x",), fedavgs=("scalars",), t_u_s=0.15)


def test_a_decision_timing_is_in_the_key_the_run_the_model_the_row_and_the_figure_and_keeps_the_seed():
    plain = plan(SWEEPS["reward"], seeds=1, modes=("v2x",), fedavgs=("scalars",), prior="none")[0]
    timed = plan(SWEEPS["reward"], seeds=1, modes=("v2x",), fedavgs=("scalars",), decision_s=1.0, credit="made")[0]
    assert timed.key == plain.key.replace("_informed", "_informed_1s-made") and timed.seed == plain.seed
    app = timed.run_config().app
    assert (app.decision_s, app.credit) == (1.0, "made") and plain.run_config().app.decision_s is None
    assert model_path("v2x", app).name == "v2x_scalars_informed_capped_1s-made.npz"
    assert figure_path(SWEEPS["reward"], "reward", REPO, {"decision": timed.decision}).name == "reward-1s-made.png"
    assert figure_path(SWEEPS["reward"], "reward", REPO, {"decision": STUDY.decision_label}).name == "reward.png"
    assert figure_path(SWEEPS["reward"], "reward", REPO, {"decision": plain.decision}).name == "reward-t_u.png"
    assert sweep_module.row(timed, {"status": "failed", "error": "x"})["decision"] == "1s-made"
    assert sweep_module.row(plain, {"status": "failed", "error": "x"})["decision"] == "t_u"
    assert spec_of(json.loads(json.dumps({"spec": asdict(timed)}))) == timed
    old = {k: v for k, v in asdict(plain).items() if k not in ("decision_s", "credit")}  # a record from before
    assert spec_of({"spec": old}) == plain
    with pytest.raises(ConfigError, match="decision_s"):
        plan(SWEEPS["reward"], seeds=1, modes=("v2x",), fedavgs=("scalars",), decision_s=0.25)


def test_a_freshness_horizon_other_than_1s_is_in_the_key_the_run_the_model_the_row_and_the_figure():
    plain = plan(SWEEPS["reward"], seeds=1, modes=("v2x",), fedavgs=("scalars",), prior="none", t_u_s=1.0)[0]
    fresh = plan(SWEEPS["reward"], seeds=1, modes=("v2x",), fedavgs=("scalars",), prior="none", t_u_s=1.0,
                 freshness_s=10.0)[0]
    assert fresh.key == plain.key.replace("_tu1", "_tu1_fresh10s") and fresh.seed == plain.seed
    assert fresh.run_config().app.freshness_s == 10.0 and plain.run_config().app.freshness_s == 1.0
    assert model_path("v2x", fresh.run_config().app).name == "v2x_scalars_informed_capped_tu1_fresh10s.npz"
    assert sweep_module.row(fresh, {"status": "failed", "error": "x"})["freshness_s"] == 10.0
    assert spec_of(json.loads(json.dumps({"spec": asdict(fresh)}))) == fresh
    old = {k: v for k, v in asdict(plain).items() if k != "freshness_s"}  # a record from before: 1 s
    assert spec_of({"spec": old}) == plain
    # figures are named by what differs from the study, whose horizon is 10 t_u: 10 s at t_u = 1 s, 1 s at 0.1 s
    assert figure_path(SWEEPS["reward"], "reward", REPO, {"t_u_s": 1.0, "freshness_s": 10.0}).name == "reward-tu1.png"
    assert figure_path(SWEEPS["reward"], "reward", REPO, {"t_u_s": 1.0, "freshness_s": 1.0}).name == \
        "reward-tu1-fresh1s.png"
    assert figure_path(SWEEPS["reward"], "reward", REPO, {"t_u_s": 0.1, "freshness_s": 1.0}).name == "reward.png"


def test_what_the_relay_server_keeps_is_in_the_key_the_run_the_row_and_the_figure_and_keeps_the_seed():
    plain = plan(SWEEPS["reward"], seeds=1, modes=("v2x",), fedavgs=("scalars",), prior="none")[0]
    split = plan(SWEEPS["reward"], seeds=1, modes=("v2x",), fedavgs=("scalars",), prior="none",
                 relay_to_server="messages")[0]
    assert split.key == plain.key.replace("_informed", "_informed_relay-messages") and split.seed == plain.seed
    assert split.run_config().comm.relay_to_server == "messages" and plain.run_config().comm.relay_to_server == "frame"
    assert figure_path(SWEEPS["reward"], "reward", REPO, {"relay_to_server": split.relay_to_server}).name == \
        "reward.png"  # the study's
    assert figure_path(SWEEPS["reward"], "reward", REPO, {"relay_to_server": plain.relay_to_server}).name == \
        "reward-relay-frame.png"
    assert sweep_module.row(split, {"status": "failed", "error": "x"})["relay_to_server"] == "messages"
    assert spec_of(json.loads(json.dumps({"spec": asdict(split)}))) == split
    old = {k: v for k, v in asdict(plain).items() if k != "relay_to_server"}  # a record from before: frames
    assert spec_of({"spec": old}) == plain
    trained = replace(split, prior="trained").run_config()
    assert Path(trained.app.qlearning.prior_path).name == "v2x_scalars_informed_capped_relay-messages.npz"
    v2n = replace(split, mode="v2n", prior="trained").run_config()  # no relays: the setting changes nothing
    assert Path(v2n.app.qlearning.prior_path).name == "v2n_scalars_informed_capped.npz"
    with pytest.raises(UsageError, match="--relay-to-server frame"):  # (messages is the study's, train's default)
        checked_prior("--prior", REPO / "no-such.npz", "v2x", trained.app, "frame")
    with pytest.raises(ConfigError, match="relay_to_server"):
        plan(SWEEPS["reward"], seeds=1, modes=("v2x",), fedavgs=("scalars",), relay_to_server="copies")


def test_a_labelled_layers_model_can_drive_behind_another_layer():
    """`--safety off --prior trained-informed-stopline-lanes-radar`: the run starts from the model trained behind
    that layer (with the run's own decision timing), and its safety figure is named for it."""
    spec = RunSpec("reward", "v2x", "scalars", 1400.0, 0, 1400.0, 7.5, 300.0, safety="off", reward="flow_merge",
                   prior=f"trained-{STUDY.layer.label}", decision_s=1.0, credit=STUDY.credit)
    app = spec.run_config().app
    assert Path(app.qlearning.prior_path).name == "v2x_scalars_informed-stopline-lanes-radar_flow_merge_1s-shielded.npz"
    assert app.safety.mode == "off" and app.decision_s == 1.0
    assert safety_path(REPO, sweep_module.figure_variant(spec, spec.prior)).name == "safety-relay-frame.png"
    study = replace(spec, relay_to_server="messages")  # the study's layer, timing and relay server
    assert safety_path(REPO, sweep_module.figure_variant(study, study.prior)).name == "safety.png"
    rule = replace(study, prior="trained-informed-stopline-lanes", credit="made")  # the settings before radar
    assert safety_path(REPO, sweep_module.figure_variant(rule, rule.prior)).name == \
        "safety-informed-stopline-lanes-1s-made.png"
    behind = replace(spec, prior="trained-informed", decision_s=None, credit="chosen")
    assert safety_path(REPO, sweep_module.figure_variant(behind, behind.prior)).name == \
        "safety-informed-t_u-relay-frame.png"
    own = RunSpec(**{**asdict(spec), "safety": STUDY.layer.label})
    assert own.prior == "trained"  # the layer's own model: the same run as the sweep of that layer makes
    assert own.key == "v2x_scalars_informed-stopline-lanes-radar_flow_merge_trained_1s-shielded_x1400_t300_seed0"


def test_a_changed_safety_layer_is_in_the_key_the_run_and_the_model_and_keeps_the_seed():
    plain = plan(SWEEPS["reward"], seeds=1, modes=("v2x",), fedavgs=("scalars",), prior="none")[0]
    changed = plan(SWEEPS["reward"], seeds=1, modes=("v2x",), fedavgs=("scalars",), prior="none",
                   safety="informed-stopline-lanes")[0]
    assert changed.key == plain.key.replace("_informed", "_informed-stopline-lanes") and changed.seed == plain.seed
    layer = changed.run_config().app.safety
    assert (layer.mode, layer.yield_at, layer.junction) == ("informed", "stop_line", "lanes")
    assert plain.run_config().app.safety == SafetyConfig()
    assert model_path("v2x", changed.run_config().app).name == "v2x_scalars_informed-stopline-lanes_capped.npz"
    assert sweep_module.row(changed, {"status": "failed", "error": "x"})["safety"] == "informed-stopline-lanes"
    with pytest.raises(ConfigError, match="safety"):
        plan(SWEEPS["reward"], seeds=1, modes=("v2x",), fedavgs=("scalars",), prior="none", safety="informed-lanes-x")


def test_a_radio_mode_without_federation_keeps_its_radios_and_drops_algorithm_2():
    specs = plan(SWEEPS["reward"], seeds=1, modes=("none", "v2x"), fedavgs=("scalars", "none"))
    assert [(s.mode, s.fedavg) for s in specs] == [("none", "none"), ("v2x", "scalars"), ("v2x", "none")]
    alone = specs[2].run_config()
    assert alone.app.fedavg == "none" and alone.comm == specs[1].run_config().comm
    assert specs[2].key.startswith("v2x_none_") and specs[2].seed == specs[1].seed
    with pytest.raises(ConfigError, match="fedavg"):
        plan(SWEEPS["reward"], seeds=1, modes=("v2x",), fedavgs=("average",))


# Corrupt records: each is redone and reported, never used. The genuine record is made once, by a real run.
SPEC = plan(SWEEPS["flow_rate"], seeds=1, modes=("none",), fedavgs=("scalars",), values=(1000.0,),
            sim_time_s=20.0)[0]
OTHER = plan(SWEEPS["flow_rate"], seeds=2, modes=("none",), fedavgs=("scalars",), values=(1000.0,),
             sim_time_s=20.0)[1]


@pytest.fixture(scope="module")
def genuine(client, tmp_path_factory) -> dict:
    out = tmp_path_factory.mktemp("genuine")
    assert run_sweep([SPEC, OTHER], out, client, progress=False) == (2, [])
    return {spec: json.loads(sweep_module.record_path(out, spec).read_text()) for spec in (SPEC, OTHER)}


def _without(record: dict, *names: str, **changes) -> dict:
    return {**{k: v for k, v in record.items() if k not in names}, **changes}


CORRUPT = {
    "binary": lambda r: b"\xff\xfe\x00\x81 not text",
    "empty object": lambda r: b"{}",
    "empty list": lambda r: b"[]",
    "truncated": lambda r: json.dumps(r).encode()[:100],
    "no metrics, 999 accidents, no checksum": lambda r: json.dumps(
        _without(r, "metrics", "checksum", accidents=999)).encode(),
    "999 accidents, no checksum": lambda r: json.dumps(_without(r, "checksum", accidents=999)).encode(),
    "tampered under its checksum": lambda r: json.dumps(
        {**r, "metrics": {**r["metrics"], "cumulative_reward": 1e9}}).encode(),
    "another run's record": None,  # OTHER's genuine record under SPEC's name
    "status unknown": lambda r: json.dumps(_without(r, "checksum", status="done")).encode(),
    "failed without its error": lambda r: json.dumps(
        {"status": "failed", "spec": r["spec"], "seed": r["seed"]}).encode(),
}


@pytest.mark.parametrize("case", CORRUPT)
def test_a_corrupt_record_is_redone_and_reported_never_used(tmp_path, client, genuine, capsys, case):
    path = sweep_module.record_path(tmp_path, SPEC)
    path.parent.mkdir(parents=True)
    corrupt = CORRUPT[case]
    path.write_bytes(json.dumps(genuine[OTHER]).encode() if corrupt is None else corrupt(genuine[SPEC]))
    done, failed = run_sweep([SPEC], tmp_path, client, retry_failed=True, progress=False)
    assert (done, failed) == (1, [])
    reports = capsys.readouterr().err.strip().splitlines()
    assert len(reports) == 1 and reports[0].startswith(f"invalid record {path}: ") and "run again" in reports[0]
    redone = json.loads(path.read_text())
    assert record_problem(redone, SPEC) is None and redone["checksum"].startswith("sha256:")
    assert _without(redone, "wall_s", "real_time_factor", "checksum") == \
        _without(genuine[SPEC], "wall_s", "real_time_factor", "checksum")  # the run itself, done again
    table = aggregate([SPEC], tmp_path)
    assert table["accidents"].tolist() == [genuine[SPEC]["accidents"]] and table.attrs["invalid"] == []


def test_a_record_of_vehicles_that_started_from_another_model_is_not_this_runs(genuine):
    """The model a run starts from is part of what its record must match: a record made from another model
    (e.g. one trained under another setting that the model's name now tells apart) is run again."""
    record = json.loads(json.dumps(genuine[SPEC]))
    record["config"]["app"]["qlearning"]["prior_path"] = "results/models/none_none_informed_flow_merge.npz"
    record["checksum"] = content_checksum(record)
    assert record_problem(record, SPEC) == "config app.qlearning.prior_path is not this run's"


def test_a_corrupt_record_of_another_run_is_left_out_of_the_table_and_reported(tmp_path, genuine):
    for spec in (SPEC, OTHER):
        path = sweep_module.record_path(tmp_path, spec)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(genuine[spec]))
    other = sweep_module.record_path(tmp_path, OTHER)
    other.write_text(json.dumps({**genuine[OTHER], "accidents": genuine[OTHER]["accidents"] + 1}))
    table = aggregate([SPEC], tmp_path)  # OTHER is not asked for, so it cannot be redone: left out
    assert table["seed_index"].tolist() == [0]
    assert table.attrs["invalid"] == [f"{other}: its checksum does not match its content"]


def test_the_sim_time_sweep_is_one_run_per_seed_read_at_each_time(tmp_path, client):
    specs = plan(SWEEPS["sim_time"], seeds=2, modes=("none", "oracle"), fedavgs=("scalars",), values=(10.0, 20.0))
    runs = sweep_module.groups(specs)
    assert len(specs) == 8 and len(runs) == 4  # (mode, seed index), each read at 10 s and 20 s
    assert all([s.sim_time_s for s in run] == [10.0, 20.0] and len({s.seed for s in run}) == 1 for run in runs)
    assert len({run[0].seed for run in runs}) == 2  # the seed index pairs the modes, as in the other sweeps
    mine = [s for s in specs if s.mode == "oracle" and s.seed_index == 1]
    done, failed = run_sweep(mine, tmp_path, client, progress=False)
    assert done == 2 and not failed
    read = [json.loads(sweep_module.record_path(tmp_path, s).read_text()) for s in mine]
    assert all(record_problem(record, s) is None for record, s in zip(read, mine, strict=True))
    alone = sweep_module.simulate([mine[0]])[0]  # a run that ends at 10 s

    def content(record: dict) -> str:  # but timings and provenance (as JSON: NaNs compare equal)
        skip = ("wall_s", "real_time_factor", "package_version", "git_revision", "checksum")
        return json.dumps({k: v for k, v in record.items() if k not in skip}, sort_keys=True)

    assert content(read[0]) == content(alone)
    assert read[1]["departed"] > read[0]["departed"]


def test_every_committed_record_is_valid():
    paths = sorted((REPO / "results" / "runs").glob("*/*.json"))
    assert len(paths) > 900
    for path in paths:
        record = json.loads(path.read_text())
        spec = spec_of(record)
        assert spec is not None and spec.key == path.stem and record_problem(record, spec) is None, path


def test_a_record_that_cannot_be_written_is_a_failure_and_the_others_are_kept(tmp_path, client):
    blocked = sweep_module.record_path(tmp_path, SPEC)
    blocked.mkdir(parents=True)  # a folder where the record should go
    done, failed = run_sweep([SPEC, OTHER], tmp_path, client, progress=False)
    assert done == 2 and [s for s, _ in failed] == [SPEC] and f"cannot write {blocked}" in failed[0][1]
    assert record_problem(json.loads(sweep_module.record_path(tmp_path, OTHER).read_text()), OTHER) is None


def test_workers_of_a_local_cluster_ignore_ctrl_c():
    client = sweep_module.connect(None, 1)
    try:
        assert set(client.run(lambda: signal.getsignal(signal.SIGINT)).values()) == {signal.SIG_IGN}
    finally:
        client.close()
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # the client's own Ctrl-C is back


def test_ctrl_c_of_a_sweep_is_one_line(tmp_path):
    cache = tmp_path / "cache"
    proc = subprocess.Popen([sys.executable, "-m", "experiments.sweep", "sim_time", "--values", "3000", "--modes",
                             "none", "--seeds", "1", "--workers", "1", "--out", str(tmp_path / "out"),
                             "--no-progress"], env={**ENV, "COSIM_CACHE": str(cache)}, start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not list(cache.glob("merge-*")):  # a worker is in its run
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGINT)  # as a terminal does: to the command and its workers
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130
    assert stderr == "experiments.sweep: interrupted\n" and stdout == ""


def test_a_prior_trained_behind_another_safety_layer_is_that_layers_model(monkeypatch, tmp_path):
    """`trained-informed` under `off`: the informed model (the same learners without their layer), in the key;
    a missing one names the command that trains it, behind its own layer."""
    monkeypatch.chdir(REPO)
    kwargs = {"seeds": 1, "modes": ("v2x",), "fedavgs": ("scalars",), "reward": "flow_merge"}
    own = plan(SWEEPS["reward"], safety="informed", prior="trained", **kwargs)[0]
    borrowed = plan(SWEEPS["reward"], safety="off", prior="trained-informed", **kwargs)[0]
    assert borrowed.run_config().app.qlearning.prior_path == own.run_config().app.qlearning.prior_path
    assert borrowed.run_config().app.safety.mode == "off"
    assert borrowed.key == own.key.replace("_informed_flow_merge_trained_", "_flow_merge_trained-informed_") != own.key
    assert borrowed.seed == own.seed
    assert plan(SWEEPS["reward"], safety="informed", prior="trained-informed", **kwargs)[0] == own  # one run
    monkeypatch.chdir(tmp_path)
    with pytest.raises(Exception, match="--safety sumo --reward flow_merge") as missing:
        plan(SWEEPS["reward"], safety="off", prior="trained-sumo", **kwargs)
    assert "--prior" in str(missing.value)
    with pytest.raises(ConfigError, match="prior"):
        plan(SWEEPS["reward"], safety="off", prior="trained-always", **kwargs)
