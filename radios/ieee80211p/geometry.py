"""The geometry the channel core reads: per sender, the nodes within range in scan order, with distance,
propagation delay, median received power and fading group, from one all-pairs pass per position update."""

from __future__ import annotations

import numpy as np

from radios.ieee80211p.spatial import SpatialGrid
from radios.ieee80211p.state import NEAR
from radios.propagation.chain import Chain
from radios.units import NS_PER_S, SPEED_OF_LIGHT_M_S

_NS_PER_M = NS_PER_S / SPEED_OF_LIGHT_M_S


def near_table(grid: SpatialGrid, stations: np.ndarray, tx_mw: float, chain: Chain) -> tuple[np.ndarray, np.ndarray]:
    """(per grid row, its nodes within range in scan order as `state.NEAR` entries; their count per row).
    Elementwise over all pairs, so exactly the values a per-sender computation gives."""
    distance = grid.distance_m
    count = np.array(grid.counts(), np.int64)
    width = int(count.max(initial=0))
    near = np.zeros((stations.size, width), NEAR)
    near["station"] = grid.in_scan_order(np.broadcast_to(stations, distance.shape))[:, :width]
    near["distance_m"] = grid.in_scan_order(distance)[:, :width]
    near["delay_ns"] = (near["distance_m"] * _NS_PER_M + 0.5).astype(np.int64)
    near["median_mw"] = tx_mw * chain.median_gain(near["distance_m"])
    near["group"] = chain.random_groups(near["distance_m"])
    return near, count
