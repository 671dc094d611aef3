"""`python -m experiments.bench run`: a short run reports its wall time, ratio, split and verdict."""

from __future__ import annotations

import re

import pytest

from experiments.bench.__main__ import main
from experiments.cli import run_cli


def test_short_run_bench_reports_wall_ratio_split_and_verdict(capsys: pytest.CaptureFixture[str]) -> None:
    assert run_cli("experiments.bench", main, ["run", "--sim-time", "5", "--repeats", "1"]) == 0
    lines = capsys.readouterr().out.splitlines()
    report = (r"v2x run of 5 s, safety informed-stopline-lanes-radar, decisions 1s-shielded, reward flow_merge, "
              r"prior trained, relay to server messages: "
              r"median wall ([\d.]+) s "
              r"\([\d.]+\); "
              r"bare SUMO ([\d.]+) s; ratio ([\d.]+)x")
    wall, bare, ratio = map(float, re.match(report, lines[0]).groups())
    half = 0.005  # the times are printed to two decimals
    assert (wall - half) / (bare + half) - 0.05 <= ratio <= (wall + half) / max(bare - half, 1e-9) + 0.05
    split = dict(part.rsplit(" ", 1) for part in lines[1].removeprefix("split (cProfile): ").split(", "))
    assert list(split) == ["vehicles' update", "802.11p", "LTE", "SUMO", "other"]
    assert 97 <= sum(int(share.removesuffix("%")) for share in split.values()) <= 103  # rounded shares of one total
    assert int(split["vehicles' update"].removesuffix("%")) > 0 and int(split["SUMO"].removesuffix("%")) > 0
    assert re.fullmatch(r"target: <= 12x bare SUMO: (met|missed)", lines[2])


def test_library_time_goes_to_the_part_that_called_it() -> None:
    import cProfile
    import pstats

    import numpy as np

    from experiments.bench.run import split
    from radios.ieee80211p.spatial import SpatialGrid

    grid = SpatialGrid(100.0)
    profiler = cProfile.Profile()
    profiler.enable()
    for _ in range(200):
        grid.rebuild(np.arange(300), np.random.default_rng(0).random((300, 2)) * 1000.0)
    profiler.disable()
    shares = split(pstats.Stats(profiler))
    assert shares["802.11p"] > 0.9 * sum(shares.values())
