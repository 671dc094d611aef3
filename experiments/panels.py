"""How a sweep's figure is laid out so that it can be read. The paper's numbers (`experiments.paper`) are drawn as
their own markers. Series that stay near zero get a second, zoomed panel. The legend sits outside the axes.

`experiments.plot` computes what is drawn (means and intervals of one variant's runs); this module only places it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from experiments.paper import CUMULATIVE_REWARD, PAPER_MODES, accident_points

ZOOM_SHARE = 0.25  # a series whose means stay below this share of the highest mean is drawn again, zoomed
PAPER_NAMES = {"none": "no FL", "v2n": "V2I FL", "v2x": "V2X FL"}
PAPER_MARKER = {"marker": "D", "markersize": 8, "markerfacecolor": "none", "markeredgewidth": 1.8,
                "linestyle": "none", "zorder": 5}


@dataclass(frozen=True)
class Series:
    """One line of an accidents figure: its label and style, x in the axis' unit, the means and their 95 % CIs."""

    label: str
    color: str
    dashed: bool
    x: np.ndarray
    mean: np.ndarray
    ci95: np.ndarray


def _draw(ax: Axes, series: Sequence[Series], paper: dict[str, list[tuple[float, int]]], x_scale: float,
          colors: dict[str, str], nudge: float) -> None:
    """The series, then the paper's points, each mode's nudged along x by `nudge` so that equal counts stay
    apart (0 / 0 / 0 at 1000 veh/h)."""
    for s in series:
        ax.errorbar(s.x, s.mean, yerr=s.ci95, marker="o", markersize=4, capsize=3, color=s.color,
                    linestyle="--" if s.dashed else "-", alpha=0.75 if s.dashed else 1.0, label=s.label)
    for k, (mode, points) in enumerate(paper.items()):
        xs, counts = zip(*points, strict=True)
        ax.plot(np.array(xs) / x_scale + (k - 1) * nudge, counts, color=colors[mode],
                label=f"paper: {PAPER_NAMES[mode]}", **PAPER_MARKER)
    ax.grid(alpha=0.3)


def accident_figure(series: Sequence[Series], sweep: str, x_scale: float, x_label: str, title: str,
                    colors: dict[str, str]) -> Figure:
    """Accidents per run against the sweep's x: every series and the paper's points, and, where some series
    stay below `ZOOM_SHARE` of the highest mean, a second panel zoomed onto them (the paper's V2I and V2X points
    included)."""
    paper = accident_points(sweep)
    highest = max((float(np.max(s.mean)) for s in series if len(s.mean)), default=0.0)
    low = [s for s in series if len(s.mean) and float(np.max(s.mean)) < ZOOM_SHARE * highest]
    fig, axes = plt.subplots(1, 2 if low else 1, figsize=(11.5 if low else 8.0, 4.2), dpi=120, squeeze=False,
                             layout="constrained")
    xs = np.concatenate([s.x for s in series] + [np.array([x for x, _ in p]) / x_scale for p in paper.values()])
    nudge = 0.012 * float(np.ptp(xs) if len(xs) else 1.0)
    for ax, drawn in zip(axes[0], (series, low), strict=False):
        _draw(ax, drawn, paper, x_scale, colors, nudge)
        ax.set_xlabel(x_label)
    axes[0][0].set_ylabel("accidents per run (mean, 95 % CI)")
    axes[0][0].set_ylim(bottom=0)
    if low:
        radio = [n for mode, points in paper.items() if mode != "none" for _, n in points]
        top = max([float(np.max(s.mean + s.ci95)) for s in low] + radio)
        axes[0][1].set_ylim(0, 1.15 * top or 1.0)
        axes[0][0].set_title("every fleet", fontsize=10)
        axes[0][1].set_title("zoomed on the fleets near zero", fontsize=10)
    fig.suptitle(title)
    entries = sorted(zip(*axes[0][0].get_legend_handles_labels(), strict=True),
                     key=lambda entry: entry[1].startswith("paper"))  # ours first, then the paper's
    fig.legend(*zip(*entries, strict=True), loc="outside right upper", fontsize=8)
    return fig


def reward_figure(labels: Sequence[str], means: np.ndarray, ci95: np.ndarray, colors: Sequence[str],
                  hatches: Sequence[str], title: str, mode_colors: dict[str, str]) -> Figure:
    """Our cumulative rewards as bars, and beside them, on their own axis (another scale), the paper's."""
    fig, (ours, paper) = plt.subplots(1, 2, figsize=(10.0, 4.2), dpi=120, width_ratios=(3.0, 1.3),
                                      layout="constrained")
    bars = ours.bar(range(len(means)), means, yerr=ci95, capsize=6, color=colors, alpha=0.85, hatch=hatches,
                    edgecolor="white")
    ours.bar_label(bars, labels=[f"{v:,.0f}" for v in means], label_type="center", fontsize=8,
                   bbox={"boxstyle": "round,pad=0.2", "facecolor": "white", "edgecolor": "none"})
    ours.set_xticks(range(len(means)), labels, fontsize=9)
    ours.set_ylabel("cumulative reward (all vehicles, 5 min)")
    ours.set_title("ours", fontsize=10)
    values = [CUMULATIVE_REWARD[m] for m in PAPER_MODES]
    drawn = paper.bar(range(len(values)), values, facecolor="none", linewidth=1.8,
                      edgecolor=[mode_colors[m] for m in PAPER_MODES])
    paper.bar_label(drawn, labels=[f"{v:,}" for v in values], fontsize=8, padding=2)
    paper.set_xticks(range(len(values)), [PAPER_NAMES[m] for m in PAPER_MODES], fontsize=9)
    paper.set_title("the paper's text", fontsize=10)
    for ax in (ours, paper):
        ax.grid(alpha=0.3, axis="y")
    fig.suptitle(title)
    return fig
