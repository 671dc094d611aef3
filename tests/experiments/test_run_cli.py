"""`python -m experiments.run` end to end: a real short run, and bad input."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def _run(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    """The command in `cwd`, which sees the committed models (`--prior trained`, the default) and nothing else."""
    models = cwd / "results" / "models"
    if not models.exists():
        models.parent.mkdir(parents=True, exist_ok=True)
        models.symlink_to(REPO / "results" / "models", target_is_directory=True)
    env = {**os.environ, "PYTHONPATH": str(REPO), "COSIM_CACHE": str(cwd / "cache")}  # SUMO's files go there
    return subprocess.run([sys.executable, "-m", "experiments.run", *args], cwd=cwd, capture_output=True,
                          text=True, env=env, timeout=300, check=False)


def test_a_short_run_prints_a_summary_and_writes_its_record(tmp_path):
    out = tmp_path / "rec.json"
    done = _run("--flow-rate", "1000", "--departure-speed", "10", "--sim-time", "30", "--seed", "3",
                "--out", str(out), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    line = done.stdout.strip()
    assert line.count("\n") == 0
    for word in ("departed=", "arrived=", "accidents=", "wall=", "real_time_factor="):
        assert word in line
    record = json.loads(out.read_text())
    assert record["config"]["traffic"]["flow_rate_veh_h"] == 1000
    assert record["config"]["traffic"]["departure_speed_m_s"] == 10
    assert record["config"]["seed"] == 3
    assert record["sim_time_s"] == 30
    assert record["departed"] == int(line.split("departed=")[1].split()[0])
    assert record["accidents"] == len(record["collisions"])


def test_default_record_goes_under_results(tmp_path):
    done = _run("--sim-time", "5", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    records = list((tmp_path / "results" / "runs").rglob("*.json"))
    assert len(records) == 1 and "seed0" in records[0].name


def test_a_run_starts_from_its_modes_trained_model_as_the_sweeps_do(tmp_path):
    """The default prior is `trained`: the committed model of the run's mode, federation and safety layer."""
    done = _run("--mode", "oracle", "--sim-time", "2", "--out", "r.json", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    prior = Path(json.loads((tmp_path / "r.json").read_text())["config"]["app"]["qlearning"]["prior_path"])
    assert prior.parent == Path("results") / "models" and prior.name.startswith("oracle_scalars_informed")
    assert (REPO / prior).is_file()
    empty = _run("--mode", "oracle", "--sim-time", "2", "--prior", "none", "--out", "e.json", cwd=tmp_path)
    assert json.loads((tmp_path / "e.json").read_text())["config"]["app"]["qlearning"]["prior_path"] is None, \
        empty.stderr


@pytest.mark.parametrize(("args", "names"), [
    (["--flow-rate", "-5"], "--flow-rate"),
    (["--flow-rate", "many"], "--flow-rate"),
    (["--departure-speed", "25"], "--departure-speed"),
    (["--sim-time", "0"], "--sim-time"),
    (["--sim-time", "nan"], "--sim-time"),
    (["--seed", "-1"], "--seed"),
    (["--colour", "red"], "--colour"),
    # huge finite values: out of the documented ranges, not an overflow or a hang inside SUMO
    (["--sim-time", "1e300"], "sim_time_s"),
    (["--t-u", "1e300"], "--t-u"),
    (["--t-u", "1e-12"], "--t-u"),
    (["--decision", "soon"], "--decision"),
    (["--decision", "0.15"], "--decision"),
    (["--flow-rate", "1e9"], "flow_rate_veh_h"),
    (["--flow-rate", "10001"], "flow_rate_veh_h"),
    (["--shares", "-0.5,1,0.5"], "shares"),
    (["--shares", "0.3,0.3,0.3"], "shares"),
    # the safety layer
    (["--safety", "strict"], "safety"),
    (["--emergency-decel", "0"], "--emergency-decel"),
    (["--emergency-decel", "nan"], "--emergency-decel"),
    (["--emergency-decel", "-4.5"], "--emergency-decel"),
    (["--sensor-range", "0"], "--sensor-range"),
    (["--sensor-range", "-150"], "--sensor-range"),
    (["--emergency-decel", "1e300"], "emergency_decel_m_s2"),
    # outages: START:END seconds within the run, on a mode with radios
    (["--bs-outage", "5:3"], "--bs-outage"),
    (["--bs-outage", "3:3"], "--bs-outage"),
    (["--server-outage", "-1:2"], "--server-outage"),
    (["--server-outage", "a:b"], "--server-outage"),
    (["--bs-outage", "10"], "--bs-outage"),
    (["--bs-outage", "1:inf"], "--bs-outage"),
    (["--server-outage", "10:400"], "--server-outage"),  # the run lasts 300 s
    (["--sim-time", "20", "--bs-outage", "1:2", "--bs-outage", "15:25"], "--bs-outage"),
    (["--mode", "none", "--bs-outage", "1:2"], "--bs-outage"),
    (["--mode", "v2x", "--comm", "oracle", "--server-outage", "1:2"], "--server-outage"),
    (["--relay-to-server", "copies"], "relay_to_server"),
    # outputs that cannot be written are refused before the run
    (["--out", "."], "--out"),
    (["--out", "file/rec.json"], "--out"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, args, names):
    (tmp_path / "file").write_text("")
    done = _run(*args, cwd=tmp_path)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and names in lines[0] and "Traceback" not in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file", "results"]  # results/: the models' link
    assert [p.name for p in (tmp_path / "results").iterdir()] == ["models"]  # no record
    assert not (tmp_path / "cache").exists()  # refused before SUMO's files were even built


def test_shares_to_a_few_digits_are_accepted(tmp_path):
    out = tmp_path / "rec.json"
    done = _run("--mode", "v2x", "--shares", "0.3333,0.3333,0.3333", "--sim-time", "1", "--out", str(out),
                cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    shares = json.loads(out.read_text())["config"]["comm"]["shares"]
    assert shares == pytest.approx([1 / 3] * 3) and sum(shares) == pytest.approx(1.0, abs=1e-15)


def test_an_outage_shows_in_the_timeline_and_in_one_line_of_its_own(tmp_path):
    out = tmp_path / "rec.json"
    done = _run("--sim-time", "30", "--seed", "3", "--bs-outage", "15:20", "--out", str(out), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    summary, outage = done.stdout.strip().splitlines()
    assert summary.startswith("departed=") and outage.startswith("bs outage 15-20 s, before / during / after:")
    record = json.loads(out.read_text())
    assert record["config"]["comm"]["lte"]["base_station_outages_s"] == [[15.0, 20.0]]
    timeline = record["timeline"]
    assert timeline["t_s"] == list(range(30))
    cellular = timeline["connectivity_cellular"]
    assert all(cellular[t] == 0 for t in range(16, 20))  # no fresh message over LTE a second into the outage
    assert min(cellular[10:15]) > 0 and min(cellular[22:30]) > 0  # before it, and back after it
    known = timeline["merge_gap_known_share"]
    assert max(known[16:20]) < min(known[10:15])


def test_an_outage_names_the_default_record(tmp_path):
    done = _run("--sim-time", "2", "--server-outage", "0.5:1", "--server-outage", "1.5:2", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    records = list((tmp_path / "results").rglob("*.json"))
    assert len(records) == 1 and records[0].stem.endswith("_seed0_server0.5-1_server1.5-2")
    assert len(done.stdout.strip().splitlines()) == 3


def test_relaying_messages_to_the_server_is_in_the_record_and_its_name(tmp_path):
    done = _run("--sim-time", "2", "--relay-to-server", "messages", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    (record,) = (tmp_path / "results").rglob("*.json")
    assert "_relay-messages_" in record.name
    assert json.loads(record.read_text())["config"]["comm"]["relay_to_server"] == "messages"
