"""The vehicle-load LTE benchmark and the LTE regression digest: small runs, determinism, the check."""

from __future__ import annotations

import json

import numpy as np

from experiments.bench import lte_digest
from experiments.bench.__main__ import main as bench_main
from experiments.bench.lte_digest import Digest
from experiments.bench.lte_vehicles import VehicleLoad, run_vehicles

SMALL = VehicleLoad(vehicles=8, sim_time_s=3.0, road_m=200.0)


def test_vehicles_come_and_go_and_every_message_ends_somewhere():
    done = run_vehicles(SMALL, seed=2)
    assert done.joined > SMALL.vehicles  # 3 s at >= 20 m/s on 200 m: some left and were replaced
    pushes, pulls = done.v2n.push_table(), done.v2n.pull_table()
    assert pushes["outcome"].size == pulls["outcome"].size > 0
    assert set(pushes["outcome"]) <= {"delivered", "ue removed", "harq exhausted"}
    assert (pulls["outcome"] == "delivered").mean() > 0.9


def test_sends_keep_each_vehicles_offset_within_the_step():
    pulls = run_vehicles(SMALL, seed=2).v2n.pull_table()
    step = SMALL.interval_ms * 1_000_000
    for node in np.unique(pulls["node"]):
        phase = pulls["pull_ns"][pulls["node"] == node] % step
        assert (phase == phase[0]).all()


def _digest(seed: int) -> str:
    digest = Digest()
    done = run_vehicles(SMALL, seed, on_batch=digest.batch)
    digest.tables(done.v2n)
    return digest.hexdigest()


def test_digest_is_reproducible_and_tells_seeds_apart():
    assert _digest(3) == _digest(3)
    assert _digest(3) != _digest(4)


def test_check_reports_a_difference_with_status_1(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(lte_digest, "scenarios", lambda full: {"tiny": lambda: _digest(3)})
    saved = tmp_path / "digests.json"
    assert bench_main(["lte_digest", "--save", str(saved)]) == 0
    assert bench_main(["lte_digest", "--check", str(saved)]) == 0
    assert "same" in capsys.readouterr().out
    saved.write_text(json.dumps({"digests": {"tiny": "0" * 64}}))
    assert bench_main(["lte_digest", "--check", str(saved)]) == 1
    assert "DIFFERENT" in capsys.readouterr().out


def test_vehicle_bench_prints_the_figures(capsys):
    assert bench_main(["lte_vehicles", "--vehicles", "5", "--sim-time", "0.5", "--repeats", "1", "--profile"]) == 0
    out = capsys.readouterr().out
    for text in ("wall: median", "push outcomes", "profiled", "LTE"):
        assert text in out
