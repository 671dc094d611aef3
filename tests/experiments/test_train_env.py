"""`python -m experiments.train_env`: shared-table Q-learners trained through the RL env, one curve row per episode."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from experiments.train_env import SharedQ

REPO = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": str(REPO)}


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "experiments.train_env", *args], capture_output=True, text=True,
                          env=ENV, cwd=REPO, timeout=600, check=False)


def test_the_update_is_q_learning_and_no_bootstrap_past_a_terminal_step():
    learner = SharedQ(np.array([[0.0, 0.0], [1.0, 3.0]]), alpha=0.5, gamma=0.9, epsilon=0.0,
                      rng=np.random.default_rng(0))
    learner.update(np.array([0, 0]), np.array([0, 1]), np.array([1.0, 1.0]), np.array([1, 1]),
                   np.array([False, True]))
    assert learner.q[0].tolist() == [0.5 * (1.0 + 0.9 * 3.0), 0.5 * 1.0]
    assert learner.act(np.array([1, 0])).tolist() == [1, 0]  # greedy with epsilon 0 (ties: the lowest)


def test_two_episodes_print_a_learning_curve_of_the_episodes_seeds():
    done = _cli("--episodes", "2", "--sim-time", "10", "--seed", "5", "--safety", "off")
    assert done.returncode == 0, done.stderr
    header, *rows = done.stdout.strip().splitlines()
    assert header.split()[:4] == ["episode", "seed", "agent_steps", "mean_reward"]
    assert [r.split()[:2] for r in rows] == [["0", "5"], ["1", "6"]]
    assert all(int(r.split()[2]) > 0 for r in rows)


@pytest.mark.parametrize(("args", "name"), [(("--epsilon", "2"), "--epsilon"), (("--mode", "lte"), "mode"),
                                            (("--episodes", "0"), "--episodes")])
def test_bad_input_is_one_line_exit_2(args, name):
    done = _cli(*args)
    assert done.returncode == 2 and name in done.stderr and len(done.stderr.strip().splitlines()) == 1
