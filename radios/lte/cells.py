"""Base-station sites and attachment: each UE attaches to the nearest site within the cell radius.

The default layout is one site (`LteConfig`: a co-simulation run puts it at the merge point);
`hex_sites` lays a hexagonal grid of a given inter-site distance for larger maps (the 3GPP macro layout
of TR 36.942 §4.2, one cell per site).
"""

from __future__ import annotations

import math

import numpy as np

from radios.config import check_int, check_positive

NO_CELL = -1


def hex_sites(center_xy_m: tuple[float, float], isd_m: float, rings: int) -> tuple[tuple[float, float], ...]:
    """Sites of a hexagonal grid: the centre plus `rings` rings (1 + 3 r (r + 1) sites)."""
    check_positive("isd_m", isd_m)
    check_int("rings", rings, 0)
    cx, cy = center_xy_m
    sites = []
    for q in range(-rings, rings + 1):
        for r in range(max(-rings, -q - rings), min(rings, -q + rings) + 1):
            sites.append((cx + isd_m * (q + r / 2.0), cy + isd_m * r * math.sqrt(3.0) / 2.0))
    return tuple(sorted(sites, key=lambda s: (round(math.hypot(s[0] - cx, s[1] - cy), 6), s)))


class Cells:
    """Site positions and the coverage radius; `attach` is vectorised over UEs."""

    def __init__(self, sites_xy_m: tuple[tuple[float, float], ...], radius_m: float) -> None:
        self.sites_xy_m = np.asarray(sites_xy_m, dtype=float).reshape(-1, 2)
        self.radius_m = radius_m

    def __len__(self) -> int:
        return len(self.sites_xy_m)

    def attach(self, xy_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For UE positions (n, 2): the serving cell index (NO_CELL outside every cell) and distance."""
        d_m = np.hypot(xy_m[:, None, 0] - self.sites_xy_m[None, :, 0],
                       xy_m[:, None, 1] - self.sites_xy_m[None, :, 1])
        nearest = np.argmin(d_m, axis=1)
        dist_m = d_m[np.arange(len(xy_m)), nearest]
        return np.where(dist_m <= self.radius_m, nearest, NO_CELL), dist_m
