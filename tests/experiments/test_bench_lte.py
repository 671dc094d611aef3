"""The LTE benchmark command line: runs a small load and reports; bad input exits with status 2."""

from __future__ import annotations

from experiments.bench.__main__ import main as bench_main
from experiments.bench.lte import run
from experiments.cli import run_cli


def test_small_run_prints_the_figures(capsys):
    assert bench_main(["lte", "--ues", "4", "--seconds", "0.5", "--repeats", "1"]) == 0
    out = capsys.readouterr().out
    for text in ("wall: median", "uplink (push -> server)", "vehicle to vehicle", "pushes delivered"):
        assert text in out


def test_bad_option_is_one_line_and_status_2(capsys):
    assert run_cli("bench", bench_main, ["lte", "--ues", "0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--ues" in err


def test_every_push_of_the_light_load_reaches_the_server():
    net = run(n_ues=5, seconds=1.0, rate_hz=10.0, message_bytes=300, seed=3)
    outcomes = net.push_table()["outcome"]
    assert outcomes.size == 50
    assert (outcomes == "delivered").mean() > 0.98
