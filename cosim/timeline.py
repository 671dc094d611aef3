"""A run's timeline, second by second: connectivity and the share of merge gaps the learners knew.

Connectivity is the share of learner pairs within 300 m holding a fresh message of each other, in total and
by path (`cosim.metrics`, sampled about once a second); the merge-gap-known share is, over the learners'
updates of that second, how often a learner approaching the merge knew of the other road's vehicles
(`cosim.merge_gap`). A base-station or relay-server outage (fault injection) and the recovery after it show
as a dip in both. Second k holds what happened in (k, k+1] s; a second without a sample is None.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from cosim.kernel import Kernel
from cosim.kinematics import Kinematics
from radios.units import NS_PER_S

if TYPE_CHECKING:
    from cosim.application import FleetApplication

CONNECTIVITY = ("any", "direct_80211p", "cellular", "relayed")


class Timeline:
    """Samples the learners' running merge-gap totals after every SUMO step (a kernel hook)."""

    def __init__(self, kernel: Kernel, app: FleetApplication) -> None:
        self.app = app
        self.kernel = kernel
        self._totals: dict[int, tuple[int, int]] = {}  # second -> running (known, asked) at its last step
        kernel.hooks.stepped.append(self._on_step)

    def _on_step(self, kin: Kinematics) -> None:
        t = self.app.totals
        self._totals[(kin.time_ns - 1) // NS_PER_S] = (t.merge_gap_known, t.merge_gap_asked)

    def to_dict(self) -> dict[str, list[Any]]:
        """Columns, one value per second so far: `t_s`, `connectivity_<path>` and `merge_gap_known_share`."""
        seconds = pd.RangeIndex(-(-self.kernel.now_ns // NS_PER_S), name="t_s")
        samples = pd.DataFrame(self.app.comm_metrics.connectivity_samples())
        table = pd.DataFrame({f"connectivity_{name}": np.nan for name in CONNECTIVITY}, index=seconds)
        if not samples.empty:
            per_second = samples.groupby((samples.pop("time_ns") - 1) // NS_PER_S).last()
            for name in CONNECTIVITY:
                table[f"connectivity_{name}"] = per_second[name]
        running = pd.DataFrame.from_dict(self._totals, orient="index", columns=["known", "asked"]).sort_index()
        gained = running.diff().fillna(running)  # each second's own counts, from the running totals
        table["merge_gap_known_share"] = (gained["known"] / gained["asked"].where(gained["asked"] > 0))
        table = table.reindex(seconds)
        out: dict[str, list[Any]] = {"t_s": seconds.tolist()}
        for column in table:
            values = table[column].to_numpy(dtype=float)
            out[column] = [None if np.isnan(v) else float(v) for v in values]
        return out


def around(timeline: dict[str, Sequence[Any]], column: str, start_s: float, end_s: float) -> tuple[float, ...]:
    """Mean of `column` over the window before `start_s` as long as the outage (or what there is of it),
    during [start_s, end_s) and the same length after `end_s`: (before, during, after), NaN where empty."""
    t = np.asarray(timeline["t_s"], dtype=float)
    values = np.array([np.nan if v is None else v for v in timeline[column]], dtype=float)
    length = end_s - start_s
    windows = ((start_s - length, start_s), (start_s, end_s), (end_s, end_s + length))
    means = []
    for lo, hi in windows:
        inside = values[(t >= np.floor(lo)) & (t < hi) & ~np.isnan(values)]
        means.append(float(inside.mean()) if inside.size else float("nan"))
    return tuple(means)
