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
    """(per grid row, its nodes within range as `state.NEAR` entries, by propagation delay and then in scan
    order; their count per row). Elementwise over all pairs, so exactly the values a per-sender computation
    gives."""
    count = np.array(grid.counts(), np.int64)
    width = int(count.max(initial=0))
    distance = grid.in_scan_order(grid.distance_m)[:, :width]
    delay = (distance * _NS_PER_M + 0.5).astype(np.int64)
    in_range = np.arange(width) < count[:, None]
    order = np.argsort(np.where(in_range, delay, np.iinfo(np.int64).max), axis=1, kind="stable")
    near = np.zeros((stations.size, width), NEAR)
    scanned = grid.in_scan_order(np.broadcast_to(stations, grid.distance_m.shape))[:, :width]
    near["station"] = np.take_along_axis(scanned, order, axis=1)
    near["distance_m"] = np.take_along_axis(distance, order, axis=1)
    near["delay_ns"] = np.take_along_axis(delay, order, axis=1)
    near["median_mw"] = tx_mw * chain.median_gain(near["distance_m"])
    near["group"] = chain.random_groups(near["distance_m"])
    return near, count
