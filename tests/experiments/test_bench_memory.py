"""`python -m experiments.bench memory`: one line per run with its peak memory, then the targets' verdicts."""

from __future__ import annotations

import re

import pytest

from experiments.bench.__main__ import main
from experiments.cli import run_cli


def test_each_run_prints_its_peak_and_the_targets_compare_the_longest_with_the_shortest(capsys):
    assert run_cli("experiments.bench", main, ["memory", "--times", "0.2,0.4"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [re.fullmatch(r"v2x (0\.2|0\.4) s: peak RSS (\d+) MB, wall \d+ s", line) is not None
            for line in lines[:2]] == [True, True]
    peaks = [int(re.search(r"peak RSS (\d+) MB", line).group(1)) for line in lines[:2]]
    assert all(50 < peak < 4096 for peak in peaks)  # a Python process with SUMO and numpy, not a unit slip
    assert re.fullmatch(r"target: the 0\.4 s run <= 1024 MB: \d+ MB \((met|missed)\)", lines[2])
    assert re.fullmatch(r"target: the 0\.4 s run <= 1\.3x the 0\.2 s run's: \d\.\d\dx \((met|missed)\)", lines[3])
    assert lines[4].startswith("load average: ") and len(lines) == 5


@pytest.mark.parametrize(("argv", "message"), [
    (["--times", "300,30"], "argument --times: '300,30' is not increasing"),
    (["--times", "0"], "argument --times: '0' is not a number > 0 and <= 86400"),
    (["--mode", "v2v"], "mode='v2v' is invalid"),
])
def test_bad_input_is_refused_in_one_line_before_any_run(capsys, argv, message):
    assert run_cli("experiments.bench", main, ["memory", *argv]) == 2
    out, err = capsys.readouterr()
    assert out == "" and message in err and len(err.strip().splitlines()) == 1
