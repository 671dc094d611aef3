"""The fleet's node id -> slot map: exact for the nodes present, and as large as their number."""

from __future__ import annotations

import numpy as np

from cosim.fleet import NO_SLOT, FleetRegistry, NodeSlots


def test_the_map_follows_the_nodes_present_not_the_nodes_ever_seen():
    slots = NodeSlots()
    present: dict[int, int] = {}
    for node in range(5000):  # ten present at a time, in order of arrival
        slots.add(np.array([node]), np.array([node % 10]))
        present[node] = node % 10
        if node >= 10:
            slots.remove(np.array([node - 10]))
            del present[node - 10]
        if node % 97 == 0:
            asked = np.arange(max(0, node - 40), node + 5)
            assert slots.slots_of(asked).tolist() == [present.get(int(n), NO_SLOT) for n in asked]
    assert slots.size == 10


def test_node_ids_are_never_reused_and_only_present_learners_are_named():
    fleet = FleetRegistry()
    assert fleet.join(["a", "b"], np.array([0, 1])).tolist() == [0, 1]
    assert fleet.leave(["a"]).tolist() == [0]
    assert fleet.join(["c"], np.array([0])).tolist() == [2]
    assert fleet.node_of == {"b": 1, "c": 2}
    assert fleet.slots_of(np.array([0, 1, 2])).tolist() == [NO_SLOT, 1, 0]
