"""`python -m experiments.bench kernel`: the kernel's overhead over bare libsumo stepping.

Times a 300 s merge run at flow rate 1400 through the kernel (SimPy clock, hooks, no radios)
and the same SUMO run stepped in a plain loop through the same bridge, subscriptions and
kinematics reader; prints both medians and their ratio. Target: kernel/bare <= 1.3.
"""

from __future__ import annotations

import statistics
from collections.abc import Sequence

from cosim.kernel import KernelConfig
from cosim.runconfig import RunConfig
from cosim.simulation import make_kernel
from experiments.bench import MAX_REPEATS, median_wall_s
from experiments.cli import ArgumentParser, number
from radios.config import MAX_TIME_S, MIN_TIME_S
from scenarios.merge import MAX_FLOW_VEH_H_PER_LANE, MergeConfig

TARGET_RATIO = 1.3


def _kernel_run(cfg: RunConfig) -> None:
    make_kernel(cfg).run()


def _bare_run(cfg: RunConfig) -> None:
    bridge = make_kernel(cfg).bridge
    step_ns = cfg.kernel.step_ns
    bridge.start()
    try:
        for k in range(1, cfg.kernel.n_steps + 1):
            bridge.step(k * step_ns)
    finally:
        bridge.close()


def main(argv: Sequence[str] | None = None) -> int:
    p = ArgumentParser(prog="python -m experiments.bench kernel", description=__doc__)
    p.add_argument("--repeats", type=number(1, MAX_REPEATS, integer=True), default=3, help="runs of each (median)")
    p.add_argument("--sim-time", type=number(MIN_TIME_S, MAX_TIME_S), default=300.0, help="simulated s")
    p.add_argument("--flow-rate", type=number(0, MAX_FLOW_VEH_H_PER_LANE), default=1400.0, help="merge inflow, veh/h")
    args = p.parse_args(argv)
    cfg = RunConfig(traffic=MergeConfig(flow_rate_veh_h=args.flow_rate), kernel=KernelConfig(sim_time_s=args.sim_time))
    _bare_run(cfg)  # warm the scenario cache and the OS file cache
    bare_all, kern_all = [], []
    for _ in range(int(args.repeats)):  # interleaved, so machine noise hits both alike
        bare_all.append(median_wall_s(lambda: _bare_run(cfg), 1)[0])
        kern_all.append(median_wall_s(lambda: _kernel_run(cfg), 1)[0])
    bare, kern = statistics.median(bare_all), statistics.median(kern_all)
    ratio = kern / bare
    print(f"bare libsumo: median {bare:.3f} s  ({', '.join(f'{s:.3f}' for s in bare_all)})")
    print(f"kernel:       median {kern:.3f} s  ({', '.join(f'{s:.3f}' for s in kern_all)})")
    verdict = "meets" if ratio <= TARGET_RATIO else "misses"
    print(f"kernel/bare = {ratio:.3f} ({verdict} the target <= {TARGET_RATIO})")
    return 0
