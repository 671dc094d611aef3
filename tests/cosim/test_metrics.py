"""The communication metrics' graph sample: connected shares by path and weakly connected components."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from cosim.knowledge import FIELDS, Knowledge, Route
from cosim.metrics import CommMetrics, weakly_connected_components


def components_by_search(edges: np.ndarray) -> int:
    """The oracle: a depth-first search over the edges taken in either direction."""
    n = len(edges)
    seen = [False] * n
    count = 0
    for start in range(n):
        if seen[start]:
            continue
        count += 1
        stack = [start]
        seen[start] = True
        while stack:
            node = stack.pop()
            for other in range(n):
                if (edges[node, other] or edges[other, node]) and not seen[other]:
                    seen[other] = True
                    stack.append(other)
    return count


@settings(max_examples=200, deadline=None)
@given(st.integers(1, 12).flatmap(lambda n: st.lists(st.booleans(), min_size=n * n, max_size=n * n)))
def test_weakly_connected_components_match_a_search(cells):
    n = math.isqrt(len(cells))
    edges = np.array(cells, dtype=bool).reshape(n, n)
    assert weakly_connected_components(edges) == components_by_search(edges)


def test_a_chain_of_one_way_edges_is_one_component_and_isolated_nodes_are_their_own():
    edges = np.zeros((6, 6), dtype=bool)
    edges[1, 0] = edges[2, 1] = edges[2, 3] = True  # 0 <- 1 <- 2 -> 3; 4 and 5 alone
    assert weakly_connected_components(edges) == 3


def test_a_sample_counts_the_fresh_pairs_within_range_by_path():
    """Three learners 100 m apart (0-1 and 1-2 within 150 m, 0-2 not); 1 heard 0 directly and 2 by relay,
    0 heard 2 (out of range: not counted), 2 heard nothing."""
    knowledge = Knowledge(capacity=3)
    now_ns = 1_000_000_000
    knowledge.store(np.array([1, 1, 0]), np.array([0, 2, 2]), np.full(3, now_ns - 10), np.full(3, now_ns),
                    np.zeros(3), np.array([Route.DIRECT_80211P, Route.RELAYED, Route.DIRECT_80211P]),
                    np.zeros((len(FIELDS), 3)))
    metrics = CommMetrics(neighbour_range_m=150.0)
    xy = np.array([[0.0, 0.0], [100.0, 0.0], [200.0, 0.0]])
    metrics.tick(now_ns, np.arange(3), xy, knowledge, freshness_ns=1_000_000)
    samples = metrics.connectivity_samples()
    assert samples["time_ns"] == [now_ns]
    assert samples["any"] == [2 / 4]  # ordered pairs within range: (1,0), (0,1), (2,1), (1,2)
    assert samples["direct_80211p"] == [1 / 4] and samples["relayed"] == [1 / 4] and samples["cellular"] == [0.0]
    assert metrics.to_dict()["connectivity_within_300m"]["components"] == 1.0  # edges 0 -> 1 <- 2: one
