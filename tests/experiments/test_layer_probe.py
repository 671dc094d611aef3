"""`experiments.layer_probe`: the safety layer alone, a fleet that always accelerates, on real SUMO."""

from __future__ import annotations

import pytest

from experiments.cli import run_cli
from experiments.layer_probe import COLUMNS, main


def _rows(text: str) -> dict[str, dict[str, str]]:
    lines = [line for line in text.splitlines() if line.startswith("| ") and not line.startswith("| mode")]
    cells = [[c.strip() for c in line.strip("|").split("|")] for line in lines]
    return {c[0]: dict(zip(COLUMNS, c[1:], strict=True)) for c in cells}


def test_behind_stop_line_the_oracle_fleet_merges_the_ramp_without_accidents(capsys):
    assert main(["--modes", "oracle", "--seeds", "1", "--sim-time", "60", "--yield-at", "stop_line"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("safety informed-stopline, 60 s, 1 seed, ")
    oracle = _rows(out)["oracle"]
    assert oracle["accidents"] == "0" and int(oracle["ramp_departed"].split(" ")[0]) >= 15


@pytest.mark.parametrize(("args", "names"), [(["--modes", "bus"], "modes"), (["--seeds", "0"], "--seeds"),
                                             (["--yield-at", "never"], "yield_at")])
def test_bad_input_is_one_line_and_exit_2(capsys, args, names):
    assert run_cli("experiments.layer_probe", main, args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and names in err
