"""The merge conflict gap from received messages, on a hand-made geometry."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.awareness import RoadCode
from cosim.knowledge import FIELDS, SPEED, Knowledge, X, Y
from cosim.merge_gap import MergeGeometry, merge_conflict_gap
from radios.units import NS_PER_S

GEOMETRY = MergeGeometry(merge_x_m=600.0, merge_y_m=0.0)


def _knowledge(senders: list[tuple[int, float, float, float, RoadCode, int]]) -> Knowledge:
    """Receiver 0 holds these (sender, x, y, speed, road, timestamp_ns) messages."""
    k = Knowledge(8)
    for s, x, y, v, road, ts in senders:
        values = np.zeros((len(FIELDS), 1))
        values[X], values[Y], values[SPEED] = x, y, v
        k.store([0], [s], [ts], [ts + 1000], [road], [0], values)
    return k


def test_gap_is_the_smallest_arrival_difference_to_the_other_road():
    now = 10 * NS_PER_S
    k = _knowledge([
        (1, 500.0, 0.0, 10.0, RoadCode.HIGHWAY_BEFORE_MERGE, now),  # same road as the ego: ignored
        (2, 600.0, -200.0, 20.0, RoadCode.RAMP, now),  # 10 s from the merge
        (3, 600.0, -90.0, 15.0, RoadCode.RAMP, now - NS_PER_S // 2),  # 90 m half a second ago: 5.5 s
    ])
    ego_time = GEOMETRY.time_to_merge_s(np.array([480.0]), np.array([0.0]), np.array([20.0]))  # 6 s
    gap, known = merge_conflict_gap(GEOMETRY, k, np.array([0]), np.array([RoadCode.HIGHWAY_BEFORE_MERGE]),
                                    ego_time, now, NS_PER_S)
    assert known.tolist() == [True]
    assert gap[0] == pytest.approx(abs(6.0 - (90.0 - 7.5) / 15.0))


def test_unknown_without_fresh_messages_from_the_other_road():
    now = 10 * NS_PER_S
    k = _knowledge([(2, 600.0, -200.0, 20.0, RoadCode.RAMP, now - 2 * NS_PER_S),  # stale
                    (3, 700.0, 0.0, 20.0, RoadCode.AFTER_MERGE, now)])  # already merged
    gap, known = merge_conflict_gap(GEOMETRY, k, np.array([0]), np.array([RoadCode.HIGHWAY_BEFORE_MERGE]),
                                    np.array([3.0]), now, NS_PER_S)
    assert known.tolist() == [False] and np.isinf(gap[0])


def test_a_vehicle_predicted_past_the_merge_does_not_count():
    now = 10 * NS_PER_S
    k = _knowledge([(2, 600.0, -10.0, 20.0, RoadCode.RAMP, now - NS_PER_S)])  # 20 m travelled since: past it
    gap, known = merge_conflict_gap(GEOMETRY, k, np.array([0]), np.array([RoadCode.HIGHWAY_BEFORE_MERGE]),
                                    np.array([3.0]), now, 2 * NS_PER_S)
    assert known.tolist() == [False] and np.isinf(gap[0])


def test_roads_from_edges():
    roads = GEOMETRY.roads(["highway_left", "ramp", "highway_right", ":merge_0"])
    assert roads.tolist() == [RoadCode.HIGHWAY_BEFORE_MERGE, RoadCode.RAMP, RoadCode.AFTER_MERGE,
                              RoadCode.AFTER_MERGE]
