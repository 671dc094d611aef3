"""`python -m experiments.bench env`: a short episode reports both walls, the overhead, the record check, the load."""

from __future__ import annotations

import re

import pytest

from experiments.bench.__main__ import main
from experiments.cli import run_cli


def test_short_env_bench_reports_walls_overhead_same_record_and_load(capsys: pytest.CaptureFixture[str]) -> None:
    assert run_cli("experiments.bench", main, ["env", "--sim-time", "5", "--repeats", "1"]) == 0
    lines = capsys.readouterr().out.splitlines()
    walls = re.match(r"v2x run of 5 s, safety informed: plain median ([\d.]+) s \([\d.]+\); through the env "
                     r"([\d.]+) s \([\d.]+\)", lines[0])
    plain, env = map(float, walls.groups())
    steps, overhead = re.match(r"env steps (\d+); overhead (-?[\d.]+) % \(-?\d+ us per step\); same record: yes",
                               lines[1]).groups()
    assert int(steps) > 0
    half = 0.005  # the walls are printed to two decimals
    assert (env - half) / (plain + half) - 1.001 <= float(overhead) / 100 <= (env + half) / (plain - half) - 0.999
    assert re.fullmatch(r"load average \(1, 5, 15 min\) before [\d.]+, [\d.]+, [\d.]+; after [\d.]+, [\d.]+, [\d.]+",
                        lines[2])
    assert re.fullmatch(r"target: <= 20 %: (met|missed)", lines[3])
