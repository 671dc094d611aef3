"""`python -m experiments.plot [SWEEP ...]`: redraw the figures from the sweeps' CSVs, without running anything.

Each figure shows the mean over seeds with its 95 % confidence interval (Student's t), one line
per mode (and federation variant). The reward sweep's table also gives `safety.png` once it holds
runs of two or more safety layers (`experiments.sweep reward --safety off|sumo|informed`).
"""

from __future__ import annotations

import io
import sys
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from cosim.safety import SafetyConfig
from experiments import panels
from experiments.atomic import atomic_file
from experiments.cli import ArgumentParser, UsageError, check_output, run_cli
from experiments.models import DEFAULT_DECISION, DEFAULT_FRESHNESS_S, DEFAULT_T_U_S, freshness_tag, t_u_tag
from experiments.study import STUDY
from experiments.sweeps import SWEEPS, Sweep

#: Two-sided 95 % quantiles of Student's t for 1..30 degrees of freedom (any statistics table).
T95 = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145, 2.131,
       2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042)
LABELS = {"none": "no FL (no communication)", "v2n": "V2N FL (cellular)", "v2x": "V2X FL (802.11p + cellular)",
          "oracle": "oracle (ideal communication)"}
ORDER = ("none", "v2n", "v2x", "oracle")
FED_ORDER = ("none", "scalars", "qtable")  # the paper's federation, then ours
FED_NAMES = {"none": "no FL", "scalars": "scalars", "qtable": "qtable"}  # none beside a radio mode: no Algorithm 2
SHORT = {"none": "no FL", "v2n": "V2N FL", "v2x": "V2X FL", "oracle": "oracle"}
COLORS = {"none": "tab:blue", "v2n": "tab:orange", "v2x": "tab:green", "oracle": "tab:red"}
DODGE = 0.008  # horizontal offset between lines, as a share of the x range


def ci95(values: pd.Series) -> float:
    """Half-width of the 95 % confidence interval of the mean (0 for a single value)."""
    n = values.count()
    if n < 2:
        return 0.0
    t = T95[n - 2] if n - 1 <= len(T95) else 1.96
    return float(t * values.std(ddof=1) / np.sqrt(n))


def summary(table: pd.DataFrame, metric: str) -> pd.DataFrame:
    """Mean and 95 % CI of `metric` per (mode, fedavg, x), over seeds, of the runs that finished."""
    ok = table[table["status"] == "ok"]
    grouped = ok.groupby(["mode", "fedavg", "x"])[metric]
    return grouped.agg(mean="mean", ci95=ci95, n="count").reset_index()


def _label(mode: str, fedavg: str, fedavgs: set[str]) -> str:
    label = LABELS.get(mode, mode)
    return f"{label}, {FED_NAMES[fedavg]}" if mode != "none" and len(fedavgs) > 1 else label


def figure_path(sweep: Sweep, name: str, out: Path, variant: dict[str, str | float] | None = None) -> Path:
    """Where the figure of the sweep run as `name` of `variant` goes (a `-quick` sweep and every variant other
    than the study's have their own, `variant_suffix`)."""
    figure = sweep.figure.replace(".png", "-quick.png") if name.endswith("-quick") else sweep.figure
    return out / figure.replace(".png", f"{variant_suffix(variant or {})}.png")


def variant_suffix(variant: dict[str, str | float]) -> str:
    """What a figure's name adds where its runs differ from the study's (`experiments.study`; a column left out
    is the study's): another safety layer (`-informed`, `-off`), t_u (`-tu1`), a freshness horizon other than the
    study's at that t_u (`-fresh1s`), decision timing (`-t_u`), relay server (`-relay-frame`) and outages
    (`-bs100-130`). Records and models keep their own names, which tag
    what differs from the paper's Algorithm 1."""
    differs = {c: str(variant[c]) for c in VARIANT_DEFAULTS if c in variant and variant[c] != VARIANT_DEFAULTS[c]}
    t_u_s = float(variant.get("t_u_s", DEFAULT_T_U_S))
    freshness_s = float(variant.get("freshness_s", STUDY.freshness_s(t_u_s)))
    tags = (differs.get("safety", ""), t_u_tag(t_u_s), freshness_tag(freshness_s, STUDY.freshness_s(t_u_s)),
            differs.get("decision", ""),
            f"relay-{differs['relay_to_server']}" if "relay_to_server" in differs else "", differs.get("outages", ""))
    return "".join(f"-{tag}" for tag in tags if tag)


def read_table(csv: Path, sweep: Sweep) -> pd.DataFrame:
    """A sweep's tidy CSV, checked for what the figure needs; UsageError naming the file if it is not one."""
    metric = "cumulative_reward" if sweep.parameter == "reward" else "accidents"
    try:
        text = csv.read_bytes().decode()
        table = pd.read_csv(io.StringIO(text))
    except UnicodeDecodeError:
        raise UsageError(f"{csv}: not UTF-8 text") from None
    except pd.errors.EmptyDataError:
        raise UsageError(f"{csv}: empty") from None
    except (pd.errors.ParserError, ValueError) as exc:
        raise UsageError(f"{csv}: not a CSV ({str(exc).strip().splitlines()[0]})") from None
    missing = [c for c in ("sweep", "mode", "fedavg", "x", "status", metric) if c not in table.columns]
    if missing:
        raise UsageError(f"{csv}: no column {missing[0]!r}: not a sweep table")
    if table.empty:
        raise UsageError(f"{csv}: no runs")
    for column in ("x", metric):
        if not pd.api.types.is_numeric_dtype(table[column]):
            raise UsageError(f"{csv}: column {column!r} is not numeric")
    unknown = sorted(set(table["mode"].astype(str)) - set(ORDER)) + \
        sorted(set(table["fedavg"].astype(str)) - set(FED_ORDER))
    if unknown:
        raise UsageError(f"{csv}: mode or federation {unknown[0]!r} is unknown")
    return table


#: The columns that tell one variant of a run from another, with the value of the records made before
#: each existed (no safety layer, Eq. (1), empty tables, no outages), and the default a figure shows otherwise.
VARIANT_COLUMNS: dict[str, str | float] = {"safety": "off", "reward": "capped", "prior": "none", "outages": "none",
                                           "t_u_s": DEFAULT_T_U_S, "freshness_s": DEFAULT_FRESHNESS_S,
                                           "decision": DEFAULT_DECISION, "relay_to_server": "frame"}
#: The study's runs (`experiments.study`), which a figure shows when its table holds several of a column (the
#: freshness horizon: the study's at the variant's t_u, `default_variant`).
VARIANT_DEFAULTS: dict[str, str | float] = {"safety": STUDY.layer.label, "reward": STUDY.reward, "prior": "trained",
                                            "outages": "none", "t_u_s": DEFAULT_T_U_S,
                                            "freshness_s": STUDY.freshness_s(DEFAULT_T_U_S),
                                            "decision": STUDY.decision_label, "relay_to_server": STUDY.relay_to_server}
#: The plot command's option of each variant column.
VARIANT_OPTIONS = {"safety": ("--safety", str), "reward": ("--reward", str), "prior": ("--prior", str),
                   "outages": ("--outages", str), "t_u_s": ("--t-u", float), "freshness_s": ("--freshness", float),
                   "decision": ("--decision", str),
                   "relay_to_server": ("--relay-to-server", str)}


def with_variants(table: pd.DataFrame) -> pd.DataFrame:
    """The table with every variant column (filled for rows of records made before it existed)."""
    return table.assign(**{c: table[c].fillna(old) if c in table else old for c, old in VARIANT_COLUMNS.items()})


def default_variant(table: pd.DataFrame, given: dict[str, str | float | None] | None = None) -> dict[str, str | float]:
    """The variant a figure shows: the columns `given` (None: not given), and per other column the table's only
    value, else the study's; the freshness horizon's among the runs at the variant's t_u, else the study's there."""
    def only_or(values: pd.Series, study: str | float) -> str | float:
        present = set(values)
        return present.pop() if len(present) == 1 else study

    table = with_variants(table)
    given = {c: v for c, v in (given or {}).items() if v is not None}
    variant = {c: given.get(c, only_or(table[c], VARIANT_DEFAULTS[c])) for c in VARIANT_COLUMNS}
    if "freshness_s" not in given:
        t_u_s = float(variant["t_u_s"])
        variant["freshness_s"] = only_or(table.loc[table["t_u_s"] == t_u_s, "freshness_s"], STUDY.freshness_s(t_u_s))
    return variant


def of_variant(table: pd.DataFrame, variant: dict[str, str | float]) -> pd.DataFrame:
    """The runs of `table` (with every variant column, see `with_variants`) whose columns equal `variant`'s."""
    table = with_variants(table)
    return table[(table[list(variant)] == pd.Series(variant)).all(axis=1)]


def variant_label(variant: dict[str, str | float]) -> str:
    """The variant's columns as a figure says them, in the table's order (those given), on one line (a
    freshness horizon of 1 s, `AppConfig`'s, left unsaid, as before it was an option)."""
    def say(column: str, value: str | float) -> str:
        if column == "t_u_s":
            return f"t_u {float(value):g} s"
        if column == "relay_to_server":
            return f"relay to server {value}"
        if column == "freshness_s":
            return f"freshness {float(value):g} s"
        return f"decisions {value}" if column == "decision" else f"{column} {value}"
    return ", ".join(say(c, variant[c]) for c in VARIANT_COLUMNS if c in variant
                     and (c != "freshness_s" or float(variant[c]) != DEFAULT_FRESHNESS_S))


def preset_label(variant: dict[str, str | float], is_study: bool, beside: tuple[str, ...] = ()) -> str:
    """A figure's short name for its settings, for its title: "study" for the study's runs, else the columns that
    differ from the study's (but those in `beside`), as `variant_label` says them; a freshness horizon is said
    wherever t_u differs, since the study's scales with it."""
    t_u_differs = float(variant.get("t_u_s", VARIANT_DEFAULTS["t_u_s"])) != VARIANT_DEFAULTS["t_u_s"]
    differs = [c for c in VARIANT_COLUMNS if c in variant and c not in beside and
               (variant[c] != VARIANT_DEFAULTS[c] or (c == "freshness_s" and t_u_differs))]
    said = [variant_label({c: variant[c]}) or f"freshness {float(variant[c]):g} s" for c in differs]
    return "study" if is_study or not said else ", ".join(said)


def plot_sweep(sweep: Sweep, table: pd.DataFrame, out: Path, variant: dict[str, str | float] | None = None) -> Path:
    """Draw one sweep's figure from the runs of one variant (safety layer, reward, prior, outages) of its tidy
    table (default: `default_variant`); returns the PNG path."""
    variant = default_variant(table, variant)
    path = figure_path(sweep, str(table["sweep"].iloc[0]), out, variant)
    is_study = path == figure_path(sweep, str(table["sweep"].iloc[0]), out)
    fig = draw_sweep(sweep, of_variant(table, variant), preset_label(variant, is_study))
    with atomic_file(path, binary=True) as file:
        fig.savefig(file, format="png")
    plt.close(fig)
    return path


def draw_sweep(sweep: Sweep, table: pd.DataFrame, preset: str) -> Figure:
    """One variant's runs of a sweep, with the paper's numbers beside them (`experiments.panels`)."""
    fedavgs = set(table.loc[table["mode"] != "none", "fedavg"])
    if sweep.parameter == "reward":
        s = summary(table, "cumulative_reward")
        s["order"] = s["mode"].map({m: i for i, m in enumerate(ORDER)})
        s["fed_order"] = s["fedavg"].map({f: i for i, f in enumerate(FED_ORDER)})
        s = s.sort_values(["order", "fed_order"])
        modes, feds = s["mode"].tolist(), s["fedavg"].tolist()
        labels = [SHORT[m] + (f"\n{FED_NAMES[f]}" if m != "none" and len(fedavgs) > 1 else "")
                  for m, f in zip(modes, feds, strict=True)]
        return panels.reward_figure(labels, s["mean"].to_numpy(), s["ci95"].to_numpy(), [COLORS[m] for m in modes],
                                    ["//" if f == "qtable" else "" for f in feds],
                                    f"Cumulative reward at 1400 veh/h, 7.5 m/s, 5 min ({preset})", COLORS)
    s = summary(table, "accidents")
    scale = sweep.x_scale
    present = set(zip(s["mode"], s["fedavg"], strict=True))
    lines = [(mode, fedavg) for mode in ORDER for fedavg in FED_ORDER if (mode, fedavg) in present]
    # Lines are nudged apart along x (a fraction of the axis) so that overlapping intervals stay readable.
    span = float(s["x"].max() - s["x"].min()) / scale or 1.0
    series = []
    for k, (mode, fedavg) in enumerate(lines):
        line = s[(s["mode"] == mode) & (s["fedavg"] == fedavg)].sort_values("x")
        x = line["x"].to_numpy() / scale + (k - (len(lines) - 1) / 2) * DODGE * span
        series.append(panels.Series(_label(mode, fedavg, fedavgs), COLORS[mode], fedavg == "qtable", x,
                                    line["mean"].to_numpy(), line["ci95"].to_numpy()))
    figure = sweep.figure.split("_")[0].removeprefix("fig")
    title = f"Fig. {figure}: accidents vs {sweep.x_label.split(' (')[0]} ({preset})"
    return panels.accident_figure(series, sweep.name, scale, sweep.x_label, title, COLORS)


SAFETY_ORDER = ("off", "sumo", "informed")  # by mode; a labelled layer (informed-stopline-lanes) takes its mode's place
SAFETY_FIGURE = "safety.png"


def safety_path(out: Path, variant: dict[str, str | float]) -> Path:
    """Where `safety.png` of a variant goes: the study's is `safety.png`; learners trained behind another layer
    (prior `trained-informed`) and another t_u, decision timing, relay server or outages add their tags."""
    prior = str(variant.get("prior", ""))
    layer = prior.removeprefix("trained-")
    tag = "" if layer in (prior, STUDY.layer.label) else f"-{layer}"
    return out / SAFETY_FIGURE.replace(".png", f"{tag}{variant_suffix({**variant, 'safety': STUDY.layer.label})}.png")


def safety_runs(table: pd.DataFrame, others: dict[str, str | float]) -> pd.DataFrame:
    """The runs of every safety layer with the variant `others` (all columns but the safety layer) and the
    paper's federation; a prior `trained-<layer>` takes that layer's own runs with `trained` (its own model)."""
    table = with_variants(table)
    own = (table["prior"] == "trained") & (str(others.get("prior")) == "trained-" + table["safety"])
    table = of_variant(table.assign(prior=table["prior"].where(~own, str(others.get("prior")))), others)
    return table[(table["mode"] == "none") | (table["fedavg"] == "scalars")]  # (a radio mode's `none` is no FL)


def one_label_per_layer(labels: set[str], own: object) -> set[str]:
    """One label of each layer mode (off, sumo, informed): where a mode has several, as `informed` has under two
    precedences, the variant's own `own`, else the study's; a mode with several and neither is left out."""
    by_mode: dict[str, set[str]] = {}
    for label in labels:
        by_mode.setdefault(SafetyConfig.from_label(label).mode, set()).add(label)
    preferred = (own, STUDY.layer.label)
    return {next(iter(several)) if len(several) == 1 else next((p for p in preferred if p in several), "")
            for several in by_mode.values()} - {""}


def plot_safety(table: pd.DataFrame, out: Path, variant: dict[str, str | float]) -> Path | None:
    """`safety.png` from the reward sweep's table (1400 veh/h, 7.5 m/s, 5 min): accidents per run by mode,
    one bar per safety layer, of the paper's federation (scalars) and the variant's reward, prior and outages;
    None when the table holds fewer than two safety layers."""
    others = {c: v for c, v in variant.items() if c != "safety"}
    table = safety_runs(table, others)
    layers = sorted(one_label_per_layer(set(table["safety"]), variant.get("safety")),
                    key=lambda label: SAFETY_ORDER.index(SafetyConfig.from_label(label).mode))
    if len(layers) < 2:
        return None
    fig, ax = plt.subplots(figsize=(9.0, 4.5), dpi=120, layout="constrained")
    width = 0.8 / len(layers)
    for k, layer in enumerate(layers):
        s = summary(table[table["safety"] == layer], "accidents").set_index("mode").reindex(ORDER)
        x = np.arange(len(ORDER)) + (k - (len(layers) - 1) / 2) * width
        bars = ax.bar(x, s["mean"], width, yerr=s["ci95"], capsize=4, label=f"safety {layer}", alpha=0.85,
                      color=f"C{k}")
        ax.bar_label(bars, labels=[f"{v:.1f}" for v in s["mean"]], fontsize=7, padding=2)
    ax.set_xticks(range(len(ORDER)), [SHORT[m] for m in ORDER])
    ax.set_ylabel("accidents per run (mean, 95 % CI)")
    preset = preset_label(variant, safety_path(out, variant) == safety_path(out, {}), ("safety", "prior"))
    ax.set_title(f"Accidents by safety layer at 1400 veh/h, 7.5 m/s, 5 min ({preset})")
    ax.legend(fontsize=9, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3, axis="y")
    path = safety_path(out, variant)
    with atomic_file(path, binary=True) as file:
        fig.savefig(file, format="png")
    plt.close(fig)
    return path


def main(argv: Sequence[str] | None = None) -> int:
    p = ArgumentParser(prog="python -m experiments.plot", description=__doc__)
    p.add_argument("sweeps", nargs="*", default=list(SWEEPS), help=f"which: {', '.join(SWEEPS)} (default all)")
    p.add_argument("--out", type=Path, default=Path("results"), help="folder of the CSVs and figures")
    for column, (option, kind) in VARIANT_OPTIONS.items():
        p.add_argument(option, dest=column, type=kind, default=None, help=f"draw the runs of this {column} (default: "
                       f"the CSV's only one, else {VARIANT_DEFAULTS[column]})")
    args = p.parse_args(argv)
    unknown = [s for s in args.sweeps if s.removesuffix("-quick") not in SWEEPS]
    if unknown:
        raise UsageError(f"sweep {unknown[0]!r} is unknown: expected one of {', '.join(SWEEPS)}")
    if not args.out.is_dir():
        raise UsageError(f"argument --out: {args.out} is {'a file' if args.out.exists() else 'missing'}, not the "
                         "folder of the sweeps' CSVs")
    tables = {}
    for name in args.sweeps:  # every table and figure path is checked before anything is drawn
        sweep, csv = SWEEPS[name.removesuffix("-quick")], args.out / f"{name}.csv"
        if not csv.is_file():
            print(f"experiments.plot: no {csv}, skipped", file=sys.stderr)
            continue
        table = read_table(csv, sweep)
        variant = default_variant(table, {c: getattr(args, c) for c in VARIANT_OPTIONS})
        if of_variant(table, variant).empty:
            raise UsageError(f"{csv} has no runs of {variant_label(variant)}")
        tables[name] = table, variant
        check_output("--out", figure_path(sweep, name, args.out, variant))
        if name == "reward":
            check_output("--out", safety_path(args.out, variant))
    for name, (table, variant) in tables.items():
        print(plot_sweep(SWEEPS[name.removesuffix("-quick")], table, args.out, variant))
        safety = plot_safety(table, args.out, variant) if name == "reward" else None
        if safety is not None:
            print(safety)
    return 0 if tables else 1


if __name__ == "__main__":
    sys.exit(run_cli("experiments.plot", main))
