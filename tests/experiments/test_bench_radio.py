"""`python -m experiments.bench radio`: both sizes run and report their cost, its growth and ns-3's time."""

from __future__ import annotations

import re
import shutil

import pytest

from experiments.bench.__main__ import main
from experiments.cli import run_cli

SIZE_LINE = (r"nodes=(\d+) frames=(\d+) receptions=(\d+) median_wall_s=([\d.]+) us_per_frame=(\d+) "
             r"us_per_reception=([\d.]+) runs_s=[\d. ]+")


def test_short_bench_prints_one_line_per_size_and_the_growth(capsys: pytest.CaptureFixture[str],
                                                              monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("NS3_REF80211P", raising=False)
    assert run_cli("experiments.bench", main, ["radio", "--duration", "0.2", "--repeats", "1"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("radio bench: line of 1000 m, 10 Hz, 200 B")
    sizes = [re.fullmatch(SIZE_LINE, line).groups() for line in lines[1:3]]
    assert [s[:2] for s in sizes] == [("100", "200"), ("200", "400")]
    reported = re.fullmatch(r"cost per reception 200/100 nodes = ([\d.]+)x, wall ([\d.]+)x "
                            r"\(target <= 1.25x: (met|missed)\)", lines[3])
    half = 0.005  # the costs are printed to two decimals
    low = (float(sizes[1][5]) - half) / (float(sizes[0][5]) + half)
    high = (float(sizes[1][5]) + half) / (float(sizes[0][5]) - half)
    assert low - 0.005 <= float(reported.group(1)) <= high + 0.005
    assert int(sizes[1][2]) > 3 * int(sizes[0][2])  # about 4x the receptions at twice the nodes
    assert lines[4] == "ns-3: not run (give --ns3 PATH or set NS3_REF80211P)"


def test_an_ns3_program_is_timed_beside_ours(capsys: pytest.CaptureFixture[str],
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("NS3_REF80211P", shutil.which("true"))  # a program that accepts the options
    assert run_cli("experiments.bench", main, ["radio", "--duration", "0.2", "--repeats", "1"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert all(re.fullmatch(SIZE_LINE + r" ns3_wall_s=[\d.]+ ns3_over_ours=[\d.]+", line) for line in lines[1:3])
    assert re.fullmatch(r"ns-3 / ours at 100 nodes = [\d.]+x \(target >= 25x: (met|missed)\)", lines[4])


@pytest.mark.parametrize(("argv", "error"), [
    (["radio", "--repeats", "0"], "argument --repeats: '0' is not an integer >= 1 and <= 1000"),
    (["radio", "--duration", "0.2", "--ns3", "/nonexistent/ns3-ref"],
     "argument --ns3: cannot run /nonexistent/ns3-ref: No such file or directory"),
    (["radio", "--duration", "0.2", "--ns3", "/bin/false"],
     "argument --ns3: /bin/false --nodes=100 --duration=0.2 exited with status 1: "),
])
def test_bad_option_is_one_line_and_status_2(capsys: pytest.CaptureFixture[str], argv: list[str],
                                             error: str) -> None:
    assert run_cli("experiments.bench", main, argv) == 2
    assert capsys.readouterr().err == f"experiments.bench: error: {error}\n"
