"""`python -m experiments.bench radio`: both sizes run and report against their targets."""

from __future__ import annotations

import re

import pytest

from experiments.bench.__main__ import main
from experiments.cli import run_cli


def test_short_bench_prints_one_line_per_size(capsys: pytest.CaptureFixture[str]) -> None:
    assert run_cli("experiments.bench", main, ["radio", "--duration", "0.2", "--repeats", "1"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("radio bench: line of 1000 m, 10 Hz, 200 B")
    pattern = r"nodes=(\d+) frames=(\d+) median_wall_s=[\d.]+ target_s=([\d.]+) \((met|MISSED)\)"
    sizes = [re.match(pattern, line).groups()[:3] for line in lines[1:]]
    assert sizes == [("100", "200", "0.02"), ("200", "400", "0.06")]


def test_bad_option_is_one_line_and_status_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert run_cli("experiments.bench", main, ["radio", "--repeats", "0"]) == 2
    error = capsys.readouterr().err
    assert error == "experiments.bench: error: argument --repeats: '0' is not an integer >= 1 and <= 1000\n"
