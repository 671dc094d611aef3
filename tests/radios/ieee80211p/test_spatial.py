"""The spatial grid: who is within range of whom, and in which order the receivers are listed."""

import numpy as np

from radios.ieee80211p.spatial import SpatialGrid


def _grid(n: int, seed: int, range_m: float = 300.0) -> tuple[SpatialGrid, np.ndarray]:
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-900.0, 900.0, (n, 2))
    slots = np.sort(rng.choice(4 * n, n, replace=False))
    grid = SpatialGrid(range_m)
    grid.rebuild(slots, xy)
    return grid, xy


def test_within_range_lists_exactly_the_other_nodes_closer_than_the_range() -> None:
    grid, xy = _grid(60, seed=1)
    for row in range(60):
        d = np.hypot(*(xy - xy[row]).T)
        expected = set(np.flatnonzero(d <= grid.range_m).tolist()) - {row}
        near = grid.within_range(row).tolist()
        assert len(near) == len(set(near)) and set(near) == expected


def test_in_scan_order_rows_start_with_the_neighbours_in_within_range_order() -> None:
    grid, _ = _grid(40, seed=2)
    pairs = np.random.default_rng(3).normal(size=(40, 40))
    ordered, counts = grid.in_scan_order(pairs), grid.counts()
    for row in range(40):
        near = grid.within_range(row)
        assert counts[row] == near.size
        np.testing.assert_array_equal(ordered[row, :counts[row]], pairs[row, near])
        # every column of the row is there once: the rest follow the neighbours
        assert sorted(ordered[row].tolist()) == sorted(pairs[row].tolist())
