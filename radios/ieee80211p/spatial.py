"""The nodes within range of each node, from one all-pairs distance pass per position update.

A fleet on a road section holds at most a few hundred radios, so the (n, n) distance matrix is
cheap, and computing it once per position update replaces one neighbour search per frame. The
receivers of a sender are listed in the order of a scan of square cells as large as the range
(the sender's cell and the eight around it, row by row), then by station: any fixed order would do,
this one is the order the random draws of the reception model are assigned in.
"""

from __future__ import annotations

import numpy as np


class SpatialGrid:
    """All-pairs distances of the indexed nodes; `in_scan_order` puts each node's neighbours first."""

    def __init__(self, range_m: float) -> None:
        self.range_m = range_m
        self.stations = np.empty(0, np.int64)
        self.distance_m = np.empty((0, 0))
        self._row_of = np.empty(0, np.int64)
        self._order = np.empty((0, 0), np.int64)
        self._flat_order = self._order
        self._count = np.empty(0, np.int64)

    def rebuild(self, stations: np.ndarray, xy: np.ndarray) -> None:
        """Index these stations (ascending) at these positions (rows of xy, metres)."""
        self.stations = stations
        cells = np.floor(xy / self.range_m).astype(np.int64)
        delta = xy[None, :, :] - xy[:, None, :]  # [i, j] = xy[j] - xy[i]
        self.distance_m = np.hypot(delta[:, :, 0], delta[:, :, 1])
        self._row_of = np.full(int(stations.max()) + 1 if stations.size else 0, -1, np.int64)
        self._row_of[stations] = np.arange(stations.size)
        offset = cells[None, :, :] - cells[:, None, :]
        near = (np.abs(offset) <= 1).all(axis=2) & (self.distance_m <= self.range_m)
        np.fill_diagonal(near, False)
        # Per row: the near nodes first, by scan position (cell offset) and then by station.
        n = stations.size
        key = np.where(near, (offset[:, :, 0] * 3 + offset[:, :, 1] + 4) * n + np.arange(n), 9 * n)
        self._order = np.argsort(key, axis=1, kind="stable")
        self._flat_order = self._order + np.arange(0, n * n, n)[:, None]  # into the flattened (n, n)
        self._count = near.sum(axis=1)

    def row(self, station: int) -> int:
        """The row of an indexed station in `stations` and `distance_m`."""
        return int(self._row_of[station])

    def in_scan_order(self, pairs: np.ndarray) -> np.ndarray:
        """An (n, n) array of values per pair of indexed nodes with each row's columns put in that row's
        scan order: `in_scan_order(p)[row, :counts()[row]]` are the values towards the other nodes within
        range of the node at `row` (a view), the columns after them those towards the nodes out of range."""
        return pairs.take(self._flat_order)

    def counts(self) -> list[int]:
        """Per row, the number of other nodes within range."""
        return self._count.tolist()
