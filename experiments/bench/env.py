"""`python -m experiments.bench env`: the RL env's overhead over a plain run of the same episode.

Times a whole 300 s `--mode v2x` run at flow 1400 (`cosim.simulation.run`) and the same run stepped through
`cosim.env.MergeParallelEnv`, every agent acting with its own tabular learner's action (so both do the same
work, and the env's record must equal the run's), interleaved `--repeats` times; prints both medians, the
overhead per episode and per env step, whether the records agree, and the load average. Target: <= 20 %.
"""

from __future__ import annotations

import json
import os
import statistics
import time
from collections.abc import Sequence
from dataclasses import replace

from cosim.env import MergeParallelEnv
from cosim.kernel import KernelConfig
from cosim.runconfig import RunConfig
from cosim.simulation import RunResult, run
from experiments.bench import add_run_options, run_config
from experiments.cli import ArgumentParser

TARGET_OVERHEAD = 0.20


def env_episode(cfg: RunConfig) -> tuple[RunResult, int]:
    """The run of `cfg` through the parallel env with the learners' own actions; its result and env steps."""
    env = MergeParallelEnv(cfg)
    try:
        _, infos = env.reset(seed=cfg.seed)
        steps = 0
        while env.agents:
            _, _, _, _, infos = env.step({a: infos[a]["learner_action"] for a in env.agents})
            steps += 1
        return env.result(), steps
    finally:
        env.close()


def timed(fn):
    start = time.perf_counter()
    out = fn()
    return time.perf_counter() - start, out


def record_text(result: RunResult) -> str:
    """The record without its wall-clock fields, to compare runs."""
    record = {k: v for k, v in result.to_record().items() if k not in ("wall_s", "real_time_factor")}
    return json.dumps(record, sort_keys=True, default=str)


def main(argv: Sequence[str] | None = None) -> int:
    p = ArgumentParser(prog="python -m experiments.bench env", description=__doc__)
    add_run_options(p)
    args = p.parse_args(argv)
    cfg = run_config(args)
    warm = replace(cfg, kernel=KernelConfig(sim_time_s=5.0))  # the scenario cache, imports, the OS file cache
    run(warm)
    env_episode(warm)
    load_before = os.getloadavg()
    plain_s, env_s, same = [], [], True
    steps = 0
    for _ in range(int(args.repeats)):  # interleaved, so machine noise hits both alike
        wall, plain = timed(lambda: run(cfg))
        plain_s.append(wall)
        wall, (through_env, steps) = timed(lambda: env_episode(cfg))
        env_s.append(wall)
        same = same and record_text(plain) == record_text(through_env)
    plain_med, env_med = statistics.median(plain_s), statistics.median(env_s)
    overhead = env_med / plain_med - 1.0
    print(f"{args.mode} run of {args.sim_time:g} s, safety {args.safety}: plain median {plain_med:.2f} s "
          f"({', '.join(f'{w:.2f}' for w in plain_s)}); through the env {env_med:.2f} s "
          f"({', '.join(f'{w:.2f}' for w in env_s)})")
    print(f"env steps {steps}; overhead {100 * overhead:.1f} % ({1e6 * (env_med - plain_med) / max(steps, 1):.0f} us "
          f"per step); same record: {'yes' if same else 'NO'}")
    load_after = os.getloadavg()
    print(f"load average (1, 5, 15 min) before {', '.join(f'{v:.2f}' for v in load_before)}; after "
          f"{', '.join(f'{v:.2f}' for v in load_after)}")
    print(f"target: <= {100 * TARGET_OVERHEAD:g} %: {'met' if overhead <= TARGET_OVERHEAD else 'missed'}")
    return 0
