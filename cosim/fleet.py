"""Who is who in the fleet: SUMO vehicle id <-> learner slot <-> radio node id.

A learner slot is a row of the learner's and the knowledge table's arrays, reused after its
vehicle leaves; a radio node id is given once per learning vehicle in order of departure and
never reused, so a message from a vehicle that left can never be taken for its successor's.
Messages name their sender by node id; everything indexed per learner uses slots.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from cosim.kinematics import Kinematics

NO_SLOT = -1


class NodeSlots:
    """Node id -> learner slot of the nodes present (NO_SLOT for the others): the present nodes' ids, sorted,
    beside their slots, so its size is the fleet on the road however many vehicles left before."""

    def __init__(self) -> None:
        self._node = np.zeros(0, dtype=np.int64)
        self._slot = np.zeros(0, dtype=np.int64)

    def add(self, nodes: np.ndarray, slots: np.ndarray) -> None:
        node = np.concatenate([self._node, nodes])
        order = np.argsort(node, kind="stable")
        self._node, self._slot = node[order], np.concatenate([self._slot, slots])[order]

    def remove(self, nodes: np.ndarray) -> None:
        keep = ~np.isin(self._node, nodes)
        self._node, self._slot = self._node[keep], self._slot[keep]

    @property
    def size(self) -> int:
        """The nodes present."""
        return self._node.size

    def slots_of(self, nodes: np.ndarray) -> np.ndarray:
        """The slot of each node id (NO_SLOT for a node not present)."""
        nodes = np.asarray(nodes, dtype=np.int64)
        if not self._node.size:
            return np.full(nodes.shape, NO_SLOT, dtype=np.int64)
        at = np.minimum(np.searchsorted(self._node, nodes), self._node.size - 1)
        return np.where(self._node[at] == nodes, self._slot[at], NO_SLOT)


class FleetRegistry:
    """The learning vehicles on the road: their slots and radio nodes."""

    def __init__(self) -> None:
        self.slot_of: dict[str, int] = {}
        self.node_of: dict[str, int] = {}  # the learners' radio node ids
        self._next_node = 0  # node ids are never reused: a message of one that left is never its successor's
        self.slot_node = np.zeros(0, dtype=np.int64)  # slot -> node id (-1: free)
        self.nodes = NodeSlots()
        self._rows_of: tuple[Kinematics, np.ndarray, np.ndarray] | None = None

    def join(self, vehicle_ids: Sequence[str], slots: np.ndarray) -> np.ndarray:
        """New learners in these slots; returns their node ids."""
        if slots.size and slots.max() >= self.slot_node.size:
            extra = int(slots.max()) + 1 - self.slot_node.size
            self.slot_node = np.concatenate([self.slot_node, np.full(extra, -1, dtype=np.int64)])
        nodes = np.arange(self._next_node, self._next_node + len(vehicle_ids), dtype=np.int64)
        self._next_node += len(vehicle_ids)
        self.node_of.update(zip(vehicle_ids, nodes.tolist(), strict=True))
        self.slot_node[slots] = nodes
        self.slot_of.update(zip(vehicle_ids, slots.tolist(), strict=True))
        self.nodes.add(nodes, slots)
        return nodes

    def leave(self, vehicle_ids: Sequence[str]) -> np.ndarray:
        """The slots of those of these vehicles that were learners, now free."""
        slots = np.array([self.slot_of.pop(v) for v in vehicle_ids if v in self.slot_of], dtype=np.int64)
        for v in vehicle_ids:
            self.node_of.pop(v, None)
        if slots.size:
            self.nodes.remove(self.slot_node[slots])
            self.slot_node[slots] = -1
        return slots

    def slots_of(self, nodes: np.ndarray) -> np.ndarray:
        """The learner slot of each node id (NO_SLOT for a node that is no longer learning)."""
        return self.nodes.slots_of(nodes)

    def alive_slots(self) -> np.ndarray:
        """Slots of the learners on the road, ascending."""
        return np.array(sorted(self.slot_of.values()), dtype=np.int64)

    def rows(self, kin: Kinematics) -> tuple[np.ndarray, np.ndarray]:
        """Rows of `kin` and slots of the learners present, in slot order (cached per step)."""
        if self._rows_of is not None and self._rows_of[0] is kin:
            return self._rows_of[1], self._rows_of[2]
        row = kin.row
        pairs = sorted((slot, row[v]) for v, slot in self.slot_of.items() if v in row)
        slots = np.fromiter((p[0] for p in pairs), dtype=np.int64, count=len(pairs))
        rows = np.fromiter((p[1] for p in pairs), dtype=np.intp, count=len(pairs))
        self._rows_of = (kin, rows, slots)
        return rows, slots
