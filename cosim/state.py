"""The learner's discrete state: headway, own speed, speed difference and merge conflict gap bins.

Each feature is cut by its strictly increasing edges into len(edges) + 1 half-open bins
(-inf, e0], (e0, e1], ..., (e_last, +inf); the merge conflict gap has two extra bins, "unknown"
(before the merge but no awareness message tells of an other-road vehicle) and "not applicable"
(past the merge point, or no merge ahead). A state is the flat (row-major) index of the four bins.

Defaults are for the Table II merge: a 30 m/s road, vehicles of max speed 20 m/s, +-1.5 m/s2, t_min 2 s.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from radios.config import ConfigError, check_increasing

# Time headway (s): 0.5 s steps up to 3 s where crashes and the Eq. (1) kink (2 s) live, then the cap
# (4 s, reward 1) and one "comfortably far" edge; the top bin (> 6 s) also holds "no leader".
DEFAULT_HEADWAY_EDGES_S = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 6.0)
# Own speed (m/s) up to the vehicles' 20 m/s; 4 m/s wide, one bin "at top speed" (> 19).
DEFAULT_SPEED_EDGES_M_S = (4.0, 8.0, 12.0, 16.0, 19.0)
# Leader minus ego (m/s), negative = closing. At 1.5 m/s2, 1 / 2.5 / 5 m/s take ~0.7 / 1.7 / 3.3 s
# of full braking to cancel; (-0.25, 0.25] is "matched speed".
DEFAULT_DV_EDGES_M_S = (-5.0, -2.5, -1.0, -0.25, 0.25, 1.0, 2.5)
# |arrival-time difference| at the merge point (s): under t_min is a conflict, over 6 s none.
DEFAULT_MERGE_GAP_EDGES_S = (1.0, 2.0, 3.0, 4.0, 6.0)


@dataclass(frozen=True)
class StateSpace:
    """Bin edges of the four state features; `index` maps fleet observations to flat state ids."""

    headway_edges_s: tuple[float, ...] = DEFAULT_HEADWAY_EDGES_S
    speed_edges_m_s: tuple[float, ...] = DEFAULT_SPEED_EDGES_M_S
    dv_edges_m_s: tuple[float, ...] = DEFAULT_DV_EDGES_M_S
    merge_gap_edges_s: tuple[float, ...] = DEFAULT_MERGE_GAP_EDGES_S

    def __post_init__(self) -> None:
        for name in ("headway_edges_s", "speed_edges_m_s", "dv_edges_m_s", "merge_gap_edges_s"):
            edges = getattr(self, name)
            if isinstance(edges, np.ndarray):
                edges = tuple(edges.tolist())
            if isinstance(edges, str) or not isinstance(edges, Sequence):
                raise ConfigError(name, edges, "a non-empty strictly increasing sequence of finite numbers")
            check_increasing(name, edges)
            object.__setattr__(self, name, tuple(float(e) for e in edges))

    @property
    def shape(self) -> tuple[int, int, int, int]:
        """Number of bins per feature: headway, speed, dv, merge gap (incl. unknown and n/a)."""
        return (
            len(self.headway_edges_s) + 1,
            len(self.speed_edges_m_s) + 1,
            len(self.dv_edges_m_s) + 1,
            len(self.merge_gap_edges_s) + 3,
        )

    @property
    def n_states(self) -> int:
        """Total number of discrete states."""
        return int(np.prod(self.shape))

    @property
    def merge_gap_unknown_bin(self) -> int:
        """Merge-gap bin of a vehicle before the merge that knows of no other-road vehicle."""
        return len(self.merge_gap_edges_s) + 1

    @property
    def merge_gap_not_applicable_bin(self) -> int:
        """Merge-gap bin of a vehicle past the merge point (no conflict to resolve)."""
        return len(self.merge_gap_edges_s) + 2

    def index(
        self,
        headway_s: np.ndarray,
        speed_m_s: np.ndarray,
        dv_m_s: np.ndarray,
        merge_gap_s: np.ndarray,
        merge_gap_known: np.ndarray,
        before_merge: np.ndarray,
    ) -> np.ndarray:
        """Flat state ids (int64) of every vehicle; inputs broadcast together.

        No leader: headway +inf or NaN (top bin) and dv NaN (the bin holding 0, "no relative motion").
        The merge gap is taken in absolute value; NaN counts as unknown; `before_merge` False wins
        over everything (not applicable), then `merge_gap_known` False (unknown). Own speed must be
        a number.
        """
        h, v, dv, gap, known, before = np.broadcast_arrays(
            np.asarray(headway_s, dtype=np.float64),
            np.asarray(speed_m_s, dtype=np.float64),
            np.asarray(dv_m_s, dtype=np.float64),
            np.asarray(merge_gap_s, dtype=np.float64),
            np.asarray(merge_gap_known, dtype=bool),
            np.asarray(before_merge, dtype=bool),
        )
        if np.isnan(v).any():
            raise ValueError("speed_m_s contains NaN")
        h_bin = _bin(self.headway_edges_s, np.where(np.isnan(h), np.inf, h))
        v_bin = _bin(self.speed_edges_m_s, v)
        dv_bin = _bin(self.dv_edges_m_s, np.where(np.isnan(dv), 0.0, dv))
        gap_abs = np.abs(gap)
        gap_bin = _bin(self.merge_gap_edges_s, np.where(np.isnan(gap_abs), 0.0, gap_abs))
        gap_bin = np.where(known & ~np.isnan(gap_abs), gap_bin, self.merge_gap_unknown_bin)
        gap_bin = np.where(before, gap_bin, self.merge_gap_not_applicable_bin)
        return np.ravel_multi_index((h_bin, v_bin, dv_bin, gap_bin), self.shape).astype(np.int64)


def _bin(edges: tuple[float, ...], x: np.ndarray) -> np.ndarray:
    """Bin i holds edges[i-1] < x <= edges[i] (bin 0 everything <= edges[0], the last bin +inf)."""
    return np.searchsorted(np.asarray(edges), x, side="left")
