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
    records = list((tmp_path / "results").rglob("*.json"))
    assert len(records) == 1 and "seed0" in records[0].name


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
    (["--t-u", "1e300"], "t_u_s"),
    (["--t-u", "1e-12"], "t_u_s"),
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
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]  # no record, no results folder
    assert not (tmp_path / "cache").exists()  # refused before SUMO's files were even built


def test_shares_to_a_few_digits_are_accepted(tmp_path):
    out = tmp_path / "rec.json"
    done = _run("--mode", "v2x", "--shares", "0.3333,0.3333,0.3333", "--sim-time", "1", "--out", str(out),
                cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    shares = json.loads(out.read_text())["config"]["comm"]["shares"]
    assert shares == pytest.approx([1 / 3] * 3) and sum(shares) == pytest.approx(1.0, abs=1e-15)
