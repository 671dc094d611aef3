"""`python -m experiments.table SWEEP`: a sweep's table as docs/results.md shows it, from its CSV, running nothing.

One row per x (per mode for the reward sweep), one column per mode and metric: the mean over seeds and its
95 % confidence interval (Student's t, as the figures draw it), "0" where every run had none, "n/a" where no
run of the mode is. The runs are those of one variant (as `experiments.plot` chooses it: the CSV's only safety
layer, reward, prior, outages and t_u, else the sweeps' defaults) and one federation of the modes with FL
(`--fedavg`; mode none has none).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from cosim.fedavg import FEDAVG_MODES
from experiments.cli import ArgumentParser, UsageError, run_cli
from experiments.plot import (
    ORDER,
    VARIANT_DEFAULTS,
    VARIANT_OPTIONS,
    ci95,
    default_variant,
    of_variant,
    read_table,
    variant_label,
)
from experiments.sweep import CAUSE_COLUMNS, SECTION_COLUMNS
from experiments.sweeps import SWEEPS, Sweep

#: What the docs call each mode.
MODE_NAMES = {"none": "none", "v2n": "V2N", "v2x": "V2X", "oracle": "oracle"}
#: Decimals of each metric's mean and interval (0 for the others: counts and rewards).
DECIMALS = {"accidents": 1, **{c: 1 for c in (*CAUSE_COLUMNS, *SECTION_COLUMNS)}, "mean_speed_m_s": 1,
            "accidents_per_1000_departed": 1, "merge_gap_known_share": 2, "safety_override_share": 2}
NUMERIC_METRICS = ("accidents", *CAUSE_COLUMNS, *SECTION_COLUMNS, "departed", "arrived", "cumulative_reward",
                   "mean_speed_m_s", "insertion_backlog", "accidents_per_1000_departed", "merge_gap_known_share",
                   "safety_override_share")


def cell(values: pd.Series, decimals: int) -> str:
    """Mean ± 95 % CI half-width, "0" if every value is 0, "n/a" if there is none (no run of that mode there)."""
    if values.empty:
        return "n/a"
    if (values == 0).all():
        return "0"
    return f"{values.mean():,.{decimals}f} ± {ci95(values):,.{decimals}f}"


def markdown(sweep: Sweep, table: pd.DataFrame, metrics: Sequence[str], fedavg: str) -> str:
    """The Markdown table of the finished runs of `table` (one variant) for mode none and the FL modes'
    federation `fedavg`."""
    ok = table[(table["status"] == "ok") & ((table["mode"] == "none") | (table["fedavg"] == fedavg))]
    modes = [m for m in ORDER if m in set(ok["mode"])]
    if sweep.parameter == "reward":
        header = ["mode", *metrics]
        rows = [[MODE_NAMES[m], *(cell(ok.loc[ok["mode"] == m, k], DECIMALS.get(k, 0)) for k in metrics)]
                for m in modes]
    else:
        scale = sweep.x_scale
        header = [sweep.x_label, *(f"{MODE_NAMES[m]}: {k}" for m in modes for k in metrics)]
        rows = []
        for x in sorted(set(ok["x"])):
            at = ok[ok["x"] == x]
            rows.append([f"{x / scale:g}", *(cell(at.loc[at["mode"] == m, k], DECIMALS.get(k, 0))
                                             for m in modes for k in metrics)])
    lines = ["| " + " | ".join(line) + " |" for line in (header, *rows)]
    return "\n".join([lines[0], "|" + "---|" * len(header), *lines[1:]])


def main(argv: Sequence[str] | None = None) -> int:
    p = ArgumentParser(prog="python -m experiments.table", description=__doc__)
    p.add_argument("sweep", help=f"which: {', '.join(SWEEPS)}")
    p.add_argument("--out", type=Path, default=Path("results"), help="folder of the CSVs")
    p.add_argument("--metrics", default="accidents,arrived", help="comma-separated CSV columns")
    p.add_argument("--fedavg", default="scalars", help=f"federation of the modes with FL: {', '.join(FEDAVG_MODES)}")
    for column, (option, kind) in VARIANT_OPTIONS.items():
        p.add_argument(option, dest=column, type=kind, default=None, help=f"the runs of this {column} (default: "
                       f"the CSV's only one, else {VARIANT_DEFAULTS[column]})")
    args = p.parse_args(argv)
    name = args.sweep.removesuffix("-quick")
    if name not in SWEEPS:
        raise UsageError(f"sweep {args.sweep!r} is unknown: expected one of {', '.join(SWEEPS)}")
    metrics = [m.strip() for m in args.metrics.split(",")]
    unknown = [m for m in metrics if m not in NUMERIC_METRICS]
    if unknown:
        raise UsageError(f"argument --metrics: {unknown[0]!r} is not one of {', '.join(NUMERIC_METRICS)}")
    if args.fedavg not in FEDAVG_MODES:
        raise UsageError(f"argument --fedavg: {args.fedavg!r} is not one of {', '.join(FEDAVG_MODES)}")
    csv = args.out / f"{args.sweep}.csv"
    if not csv.is_file():
        raise UsageError(f"argument --out: no {csv}: run `python -m experiments.sweep {name}` first")
    table = read_table(csv, SWEEPS[name])
    variant = default_variant(table, {c: getattr(args, c) for c in VARIANT_OPTIONS})
    runs = of_variant(table, variant)
    if runs.empty:
        raise UsageError(f"{csv} has no runs of {variant_label(variant)}")
    print(markdown(SWEEPS[name], runs, metrics, args.fedavg))
    return 0


if __name__ == "__main__":
    sys.exit(run_cli("experiments.table", main))
