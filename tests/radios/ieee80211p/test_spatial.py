"""The spatial grid: who is within range of whom, and in which order the receivers are listed."""

import numpy as np

from radios.ieee80211p.spatial import SpatialGrid

N = 60


def _grid(seed: int, range_m: float = 300.0) -> tuple[SpatialGrid, np.ndarray, np.ndarray]:
    """A grid of N nodes scattered over 1.8 km x 1.8 km, and the column index of every pair in scan order."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-900.0, 900.0, (N, 2))
    stations = np.sort(rng.choice(4 * N, N, replace=False))
    grid = SpatialGrid(range_m)
    grid.rebuild(stations, xy)
    return grid, xy, grid.in_scan_order(np.broadcast_to(np.arange(N), (N, N)))


def test_each_row_starts_with_exactly_the_other_nodes_within_range() -> None:
    grid, xy, column = _grid(seed=1)
    counts = grid.counts()
    for row in range(N):
        d = np.hypot(*(xy - xy[row]).T)
        near = column[row, :counts[row]].tolist()
        assert len(near) == len(set(near))
        assert set(near) == set(np.flatnonzero(d <= grid.range_m).tolist()) - {row}
        assert sorted(column[row].tolist()) == list(range(N))  # every column once: the others follow


def test_neighbours_come_cell_by_cell_then_by_station() -> None:
    """The scan: the sender's cell and the eight around it row by row (cells as large as the range), and
    within a cell by station (the order the reception model's random draws are assigned in)."""
    grid, xy, column = _grid(seed=2)
    cell = np.floor(xy / grid.range_m).astype(int)
    for row, n in enumerate(grid.counts()):
        near = column[row, :n]
        dx, dy = (cell[near] - cell[row]).T
        assert np.all(np.abs(dx) <= 1) and np.all(np.abs(dy) <= 1)
        key = ((dx + 1) * 3 + (dy + 1)) * N + near  # stations ascend with the row index
        assert np.all(np.diff(key) > 0)


def test_any_pair_array_is_put_in_the_same_order() -> None:
    grid, _, column = _grid(seed=3)
    pairs = np.random.default_rng(4).normal(size=(N, N))
    np.testing.assert_array_equal(grid.in_scan_order(pairs), np.take_along_axis(pairs, column, axis=1))
