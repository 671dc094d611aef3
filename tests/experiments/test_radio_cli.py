"""`python -m experiments.radio`: the PDR CSV, the statistics line, and one-line errors for bad input."""

from __future__ import annotations

import subprocess
import sys

import pytest

from experiments.cli import run_cli
from experiments.radio import main


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, list[str], str]:
    status = run_cli("experiments.radio", main, list(argv))
    out, err = capsys.readouterr()
    return status, out.splitlines(), err


def test_probe_layout_counts_every_receiver_in_every_bin(capsys: pytest.CaptureFixture[str]) -> None:
    status, lines, err = run(capsys, "--layout", "probe", "--duration", "0.5", "--max-distance", "300",
                             "--bin", "100", "--seed", "4")
    assert status == 0
    assert lines[0] == "bin_lo_m,expected,received,pdr"
    rows = [line.split(",") for line in lines[1:]]
    assert [r[0] for r in rows] == ["0", "100", "200"]
    # node 0 beacons 5 times; receivers every 5 m: 19 in [0, 100), 20 in [100, 200), 21 in [200, 300]
    assert [int(r[1]) for r in rows] == [5 * 19, 5 * 20, 5 * 21]
    assert [r[3] for r in rows] == ["1.000000"] * 3  # a lone sender 300 m away at most: all decoded
    assert err.startswith("transmissions=5 receptions=300 simulated_s=0.5 wall_s=")
    assert "tx_per_wall_s=" in err and err.count("\n") == 1


def test_line_layout_with_fading_loses_frames_far_away(capsys: pytest.CaptureFixture[str]) -> None:
    status, lines, _ = run(capsys, "--nodes", "20", "--length", "1900", "--duration", "1",
                           "--nakagami-m", "1", "--bin", "500", "--max-distance", "2000")
    assert status == 0
    pdr = [float(line.split(",")[3]) for line in lines[1:]]
    assert len(pdr) == 4
    # Rayleigh fading (m = 1): 0.91-0.95 of the frames within 500 m and 0.12 beyond 1,500 m are decoded over
    # seeds 0-2 at c5b6c66 (the same on the channel core's per-group draws, a new stream)
    assert pdr[0] > 0.9 and pdr[-1] < 0.2


def test_an_empty_bin_has_no_ratio(capsys: pytest.CaptureFixture[str]) -> None:
    _, lines, _ = run(capsys, "--nodes", "2", "--length", "10", "--duration", "0.2", "--bin", "5",
                      "--max-distance", "20")
    # two nodes 10 m apart, two beacons each
    assert lines[1:] == ["0,0,0,nan", "5,0,0,nan", "10,4,4,1.000000", "15,0,0,nan"]


@pytest.mark.parametrize(("argv", "message"), [
    (["--layout", "grid"], "argument --layout: invalid choice: 'grid'"),
    (["--nodes", "2.5"], "argument --nodes: '2.5' is not an integer >= 1"),
    (["--duration", "0"], "argument --duration: '0' is not a number >= 1e-06 and <= 86400"),
    # huge or tiny finite values: bounded before anything is allocated or run
    (["--interval", "1e-12"], "argument --interval: '1e-12' is not a number >= 1e-06 and <= 86400"),
    (["--interval", "1e300"], "argument --interval: '1e300' is not a number >= 1e-06 and <= 86400"),
    (["--duration", "1e300"], "argument --duration: '1e300' is not a number >= 1e-06 and <= 86400"),
    (["--max-distance", "1e300"], "argument --max-distance: '1e300' is not a number > 0 and <= 100000"),
    (["--length", "1e300"], "argument --length: '1e300' is not a number > 0 and <= 100000"),
    (["--bin", "1e-9"], "argument --bin: 1e-09 is invalid: expected a bin of at least --max-distance / 1,000,000"),
    (["--nodes", "1000000000"], "argument --nodes: '1000000000' is not an integer >= 1 and <= 10000"),
    (["--interval", "1e-6", "--duration", "100"], "argument --interval: 1e-06 is invalid: 10,000,000,000 frames"),
    (["--tx-power", "-1e300"], "argument --tx-power: -1e+300 is invalid"),  # a negative value is a value
    (["--payload", "5000"], "argument --payload: '5000' is not an integer >= 0 and <= 2296"),
    (["--rate", "7"], "argument --rate: 7.0 is invalid: expected one of 3.0, 4.5, 6.0"),
    (["--tx-power", "90"], "argument --tx-power: 90.0 is invalid: expected a number in [-30, 45]"),
    (["--nakagami-m", "0.1"], "argument --nakagami-m: 0.1 is invalid: expected 0 (no fading) or a number"),
    (["--exponent", "nan"], "argument --exponent: 'nan' is not a number"),
    (["--pathloss", "hata"], "argument --pathloss: invalid choice: 'hata'"),
    (["--seed", "-1"], "argument --seed: '-1' is not an integer >= 0"),
    (["--bogus"], "unrecognized arguments: --bogus"),
])
def test_bad_input_is_one_line_naming_the_option(capsys: pytest.CaptureFixture[str], argv: list[str],
                                                 message: str) -> None:
    status, lines, err = run(capsys, *argv)
    assert status == 2
    assert lines == []
    assert err.startswith("experiments.radio: error: ") and message in err
    assert err.count("\n") == 1


def test_the_module_runs_as_a_command() -> None:
    done = subprocess.run([sys.executable, "-m", "experiments.radio", "--interval", "-1"],
                          capture_output=True, text=True, check=False)
    assert done.returncode == 2
    assert done.stderr == "experiments.radio: error: argument --interval: '-1' is not a number >= 1e-06 and <= 86400\n"
