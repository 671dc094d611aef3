"""`python -m experiments.layer_probe [--modes ...] [--seeds 10] [--sim-time 300] [--policy accelerate|headway]
[--safety-layer options]`: the safety layer alone, without what the learners learnt.

Every learner is frozen on a fixed table. `accelerate` (default) wants to accelerate in every state, so the
`informed` layer alone sets each speed (from the radar leader and what the vehicle heard of the other road).
`headway` keeps the reward's safe time headway t_min (Eq. (1), and the headway term of `flow_merge`) by rule:
it decelerates in the headway bins that end at least 0.5 s below t_min, keeps its speed in the bin that
ends at t_min, and accelerates above: the behaviour the reward asks of a learner, with no learning. At a
t_min of 2 s one lane carries at most 3600 / (2 + 7.5 / 20) = 1516 veh/h (vehicle length and minimum
gap 7.5 m, at 20 m/s): less than Table II's 2250 + 1400 veh/h. Each
mode runs the reward sweep's point and traffic seeds (1400 veh/h, 7.5 m/s); the table printed is the mean
± 95 % CI over the seeds of the accidents, the merge conflicts among them that either vehicle knew of and
those that neither did (`cosim.road_log`'s causes), the ramp vehicles that departed, all departures,
arrivals and the mean speed. What it isolates:
how much a mode's information lets the layer merge the ramp's demand without accidents.
"""

from __future__ import annotations

import sys
import tempfile
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd

from cosim.appconfig import MODES
from cosim.qtable_file import save_q_table
from cosim.road_log import count_by_cause
from cosim.runconfig import RunConfig
from cosim.simulation import assemble
from cosim.state import StateSpace
from experiments.cli import ArgumentParser, number, run_cli
from experiments.configs import add_layer_options, layer_from_args
from experiments.sweeps import SWEEPS, plan
from experiments.table import MODE_NAMES, cell
from radios.config import MAX_TIME_S, MIN_TIME_S, check_choice

DECELERATE, KEEP, ACCELERATE = 0, 1, 2  # the action indices of cosim.qlearning
POLICIES = ("accelerate", "headway")
HEADWAY_BAND_S = 0.5  # `headway` keeps its speed in the headway bin that ends at t_min (0.5 s wide by default)
MAX_SEEDS = 100
COLUMNS = ("accidents", "merge_known", "merge_unknown", "ramp_departed", "departed", "arrived", "mean_speed_m_s")
DECIMALS = {"accidents": 1, "merge_known": 1, "merge_unknown": 1, "mean_speed_m_s": 1}


def parser() -> ArgumentParser:
    p = ArgumentParser(prog="python -m experiments.layer_probe", description=__doc__.split("\n\n")[1])
    p.add_argument("--modes", default="none,v2n,v2x,oracle", help="comma-separated modes")
    p.add_argument("--seeds", type=number(1, MAX_SEEDS, integer=True), default=10, help="seeds (the reward sweep's)")
    p.add_argument("--sim-time", type=number(MIN_TIME_S, MAX_TIME_S), default=300.0, help="simulated s")
    p.add_argument("--policy", default="accelerate",
                   help="what every learner wants: accelerate (always) or headway (keep the reward's t_min)")
    add_layer_options(p)
    return p


def policy_actions(policy: str, states: StateSpace, t_min_s: float) -> np.ndarray:
    """The action `policy` takes in every state of `states` (see the module's docstring)."""
    check_choice("policy", policy, POLICIES)
    if policy == "accelerate":
        return np.full(states.n_states, ACCELERATE)
    upper = np.array([*states.headway_edges_s, np.inf])  # bin i holds (edge i-1, edge i]
    by_bin = np.where(upper <= t_min_s - HEADWAY_BAND_S, DECELERATE, np.where(upper <= t_min_s, KEEP, ACCELERATE))
    headway_bin = np.unravel_index(np.arange(states.n_states), states.shape)[0]
    return by_bin[headway_bin]


def policy_table(path: Path, policy: str, states: StateSpace, t_min_s: float) -> str:
    """A Q-table file whose best action in every state is `policy`'s."""
    actions = policy_actions(policy, states, t_min_s)
    q = np.zeros((states.n_states, 3))
    q[np.arange(actions.size), actions] = 1.0
    save_q_table(path, q, np.ones((states.n_states, 3), dtype=np.int64))
    return str(path)


def probe_run(config: RunConfig, table: str) -> dict[str, float]:
    """One run of `config` with every learner frozen on `table`: its accidents, departures and speed."""
    app = config.app
    assert app is not None
    config = replace(config, app=replace(app, qlearning=replace(app.qlearning, frozen=True, prior_path=table)))
    simulation = assemble(config)
    simulation.kernel.run()
    result = simulation.result(0.0)
    causes = count_by_cause(result.causes)
    ramp = sum(v.startswith("ramp") for v in simulation.kernel.departed)
    return {"accidents": result.accidents, "merge_known": causes["merge_known"],
            "merge_unknown": causes["merge_unknown"], "ramp_departed": ramp, "departed": result.departed,
            "arrived": result.arrived, "mean_speed_m_s": result.mean_speed_m_s}


def markdown(rows: pd.DataFrame) -> str:
    lines = ["| mode | " + " | ".join(COLUMNS) + " |", "|---" * (len(COLUMNS) + 1) + "|"]
    for mode, runs in rows.groupby("mode", sort=False):
        lines.append(f"| {MODE_NAMES[mode]} | " + " | ".join(cell(runs[c], DECIMALS.get(c, 0)) for c in COLUMNS)
                     + " |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    modes = tuple(dict.fromkeys(m.strip() for m in args.modes.split(",")))
    for mode in modes:
        check_choice("modes", mode, MODES)
    layer = layer_from_args(args)
    specs = plan(SWEEPS["reward"], seeds=int(args.seeds), modes=modes, fedavgs=("scalars",), safety=layer.label,
                 reward="flow_merge", sim_time_s=args.sim_time)
    rows = []
    with tempfile.TemporaryDirectory(prefix="layer-probe-") as scratch:
        app = specs[0].run_config().app
        assert app is not None
        table = policy_table(Path(scratch) / f"{args.policy}.npz", args.policy, app.states, app.t_min_s)
        for spec in specs:
            rows.append({"mode": spec.mode, **probe_run(spec.run_config(), table)})
    seeds = int(args.seeds)
    fleet = "always accelerates" if args.policy == "accelerate" else f"keeps a {app.t_min_s:g} s time headway"
    print(f"safety {layer.label}, {args.sim_time:g} s, {seeds} seed{'s' if seeds > 1 else ''}, a fleet that "
          f"{fleet} (mean ± 95 % CI):")
    print(markdown(pd.DataFrame(rows)))
    return 0


if __name__ == "__main__":
    sys.exit(run_cli("experiments.layer_probe", main))
