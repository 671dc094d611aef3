"""Uniform grid over node positions: the nodes within range of a sender without looking at all pairs."""

from __future__ import annotations

import numpy as np


class SpatialGrid:
    """Square cells as large as the range: a sender's receivers are in its cell or the eight around it."""

    def __init__(self, range_m: float) -> None:
        self.range_m = range_m
        self._slots = np.empty(0, np.int64)
        self._xy = np.empty((0, 2))
        self._cells: dict[tuple[int, int], np.ndarray] = {}
        self._near: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}

    def rebuild(self, slots: np.ndarray, xy: np.ndarray) -> None:
        """Index these node slots at these positions (rows of xy, metres)."""
        self._slots, self._xy = slots, xy
        cells = np.floor(xy / self.range_m).astype(np.int64)
        order = np.lexsort((cells[:, 1], cells[:, 0]))
        keys, starts = np.unique(cells[order], axis=0, return_index=True)
        bounds = np.append(starts, order.size)
        self._cells = {(int(cx), int(cy)): order[bounds[i]:bounds[i + 1]] for i, (cx, cy) in enumerate(keys)}
        self._near = {}

    def within_range(self, xy: np.ndarray, exclude: int) -> tuple[np.ndarray, np.ndarray]:
        """(slots, distances in metres) of the indexed nodes other than `exclude` within range of xy."""
        cell = (int(np.floor(xy[0] / self.range_m)), int(np.floor(xy[1] / self.range_m)))
        near = self._near.get(cell)
        if near is None:
            parts = [self._cells.get((cell[0] + i, cell[1] + j)) for i in (-1, 0, 1) for j in (-1, 0, 1)]
            index = np.concatenate([p for p in parts if p is not None] or [np.empty(0, np.int64)])
            near = self._near[cell] = (self._slots[index], self._xy[index])
        slots, near_xy = near
        delta = near_xy - xy
        distance = np.hypot(delta[:, 0], delta[:, 1])
        inside = (distance <= self.range_m) & (slots != exclude)
        return slots[inside], distance[inside]
