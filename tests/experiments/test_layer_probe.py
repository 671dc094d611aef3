"""`experiments.layer_probe`: the safety layer alone, a fleet on a fixed policy, on real SUMO."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.state import StateSpace
from experiments.cli import run_cli
from experiments.layer_probe import ACCELERATE, COLUMNS, DECELERATE, KEEP, main, policy_actions


def _rows(text: str) -> dict[str, dict[str, str]]:
    lines = [line for line in text.splitlines() if line.startswith("| ") and not line.startswith("| mode")]
    cells = [[c.strip() for c in line.strip("|").split("|")] for line in lines]
    return {c[0]: dict(zip(COLUMNS, c[1:], strict=True)) for c in cells}


def test_behind_stop_line_the_oracle_fleet_merges_the_ramp_without_accidents(capsys):
    assert main(["--modes", "oracle", "--seeds", "1", "--sim-time", "60", "--yield-at", "stop_line",
                 "--junction", "point", "--precedence", "rule"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("safety informed-stopline, 60 s, 1 seed, ")
    oracle = _rows(out)["oracle"]
    assert oracle["accidents"] == "0" and int(oracle["ramp_departed"].split(" ")[0]) >= 15


def test_the_headway_policy_brakes_below_t_min_keeps_just_under_it_and_accelerates_above():
    states = StateSpace(headway_edges_s=(0.5, 1.0, 1.5, 2.0, 3.0))
    actions = policy_actions("headway", states, t_min_s=2.0).reshape(states.shape)
    by_headway_bin = actions[:, 0, 0, 0]
    assert by_headway_bin.tolist() == [DECELERATE, DECELERATE, DECELERATE, KEEP, ACCELERATE, ACCELERATE]
    assert (actions == by_headway_bin[:, None, None, None]).all()  # the other features do not matter
    at_3 = policy_actions("headway", states, t_min_s=3.0).reshape(states.shape)[:, 0, 0, 0]
    assert at_3.tolist() == [DECELERATE] * 4 + [KEEP, ACCELERATE]
    assert (policy_actions("accelerate", states, t_min_s=2.0) == ACCELERATE).all()
    assert np.unique(policy_actions("headway", StateSpace(), t_min_s=2.0)).size == 3


@pytest.mark.parametrize(("args", "names"), [(["--modes", "bus"], "modes"), (["--seeds", "0"], "--seeds"),
                                             (["--yield-at", "never"], "yield_at"), (["--policy", "brake"], "policy")])
def test_bad_input_is_one_line_and_exit_2(capsys, args, names):
    assert run_cli("experiments.layer_probe", main, args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and names in err
