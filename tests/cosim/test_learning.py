"""The learner demonstrably learns: a Q-table trained for 30 min, frozen and greedy, crashes clearly less.

Without a safety layer (`off`), where the learner alone stands between a vehicle and a crash."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from cosim.appconfig import mode_preset
from cosim.kernel import KernelConfig
from cosim.learning_config import QLearningConfig
from cosim.qtable_file import load_q_table
from cosim.runconfig import RunConfig
from cosim.safety import SafetyConfig
from cosim.simulation import run


def test_a_trained_frozen_policy_causes_clearly_fewer_accidents(scenario_cache, tmp_path):
    comm, app = mode_preset("none")
    app = replace(app, safety=SafetyConfig(mode="off"))
    table = tmp_path / "trained.npz"
    training = run(RunConfig(kernel=KernelConfig(sim_time_s=1800), seed=1000, comm=comm, app=app),
                   cache_dir=scenario_cache, save_model=table)
    _, visits = load_q_table(table)
    assert training.metrics["q_updates"] == int(visits.sum()) > 100_000
    trained = replace(app, qlearning=QLearningConfig(frozen=True, prior_path=str(table)))
    untrained = replace(app, qlearning=QLearningConfig(frozen=True))  # greedy on zeros: ties broken at random
    accidents = {"trained": [], "untrained": []}
    for seed in (1, 2, 3):
        for name, cfg in (("trained", trained), ("untrained", untrained)):
            result = run(RunConfig(seed=seed, comm=comm, app=cfg), cache_dir=scenario_cache)
            assert result.metrics["q_updates"] == 0  # frozen: nothing learnt during evaluation
            accidents[name].append(result.accidents)
    assert all(t < 0.7 * u for t, u in zip(accidents["trained"], accidents["untrained"], strict=True)), accidents
    assert np.mean(accidents["untrained"]) > 50  # untrained all-autonomous traffic really crashes
