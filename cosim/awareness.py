"""The awareness message (Algorithm 1, step 2) as one record type: rows of a structured numpy array.

A vehicle's message is one `MESSAGE` row; what one transmission carries is a frame: the sender's own
row, then the rows it piggybacks as a relay (a dual-radio vehicle, Table I scenario 3). `Frames`
holds many frames as one array of rows, with the sparse Q-tables of the rows (`qtable` federation)
flat over entries. The application builds them, `cosim.codec` turns them into the bytes the radios
carry and back, the relay forwards rows, the knowledge table stores rows.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from functools import cached_property
from typing import NamedTuple

import numpy as np

#: The float fields of a message; they travel as float32 (positions keep ~0.5 mm at 5 km).
FLOAT_FIELDS = ("x_m", "y_m", "speed_m_s", "accel_m_s2", "heading_deg", "headway_s", "reward",
                "learning_rate", "discount_factor")
#: One message: sender (its radio node id), generation time, the float fields, where it drives.
MESSAGE = np.dtype([("sender_id", "<u4"), ("timestamp_ns", "<i8")] + [(name, "<f4") for name in FLOAT_FIELDS]
                   + [("road", "u1")])
#: A frame carries at most this many piggybacked messages (their count travels as one byte).
MAX_PIGGYBACK = 255
#: A message as one opaque item of its size: what `take_rows` and `put_rows` copy.
_ITEM = np.dtype((np.void, MESSAGE.itemsize))


def take_rows(rows: np.ndarray, index: np.ndarray) -> np.ndarray:
    """`rows[index]` of MESSAGE rows, each copied whole (under fancy indexing numpy copies a structured item
    field by field, some 50x slower than the 49 bytes at once)."""
    return rows.view(_ITEM)[index].view(MESSAGE)


def put_rows(table: np.ndarray, index: np.ndarray | tuple[np.ndarray, ...], rows: np.ndarray) -> None:
    """`table[index] = rows` of MESSAGE rows, each copied whole (as `take_rows`)."""
    table.view(_ITEM)[index] = rows.view(_ITEM)


class RoadCode(IntEnum):
    """Where the sender drives, relative to the merge."""

    HIGHWAY_BEFORE_MERGE = 0
    RAMP = 1
    AFTER_MERGE = 2


class QTables(NamedTuple):
    """Sparse Q-tables of some rows: entry j belongs to row `row[j]` (rows ascending), flat index
    `index[j]` (state * n_actions + action, ascending within a row), value and visit count."""

    row: np.ndarray
    index: np.ndarray
    value: np.ndarray
    visits: np.ndarray

    def of_rows(self, rows: np.ndarray) -> QTables:
        """The entries of `rows` (distinct, ascending), renumbered 0, 1, ... in that order."""
        position = np.full(int(self.row.max(initial=-1)) + 1, -1, dtype=np.int64)
        inside = rows[rows < position.size]
        position[inside] = np.flatnonzero(rows < position.size)
        keep = position[self.row] >= 0
        return QTables(position[self.row[keep]], self.index[keep], self.value[keep], self.visits[keep])

    def most_visited(self, cap: np.ndarray) -> QTables:
        """At most `cap[r]` entries of each row r: its most visited ones, in their order."""
        keep = most_visited(self.row, self.visits, cap)
        return QTables(self.row[keep], self.index[keep], self.value[keep], self.visits[keep])


def most_visited(row: np.ndarray, visits: np.ndarray, cap: np.ndarray | int) -> np.ndarray:
    """Positions (ascending) of the at most `cap` (per row, or for all) most visited entries of each row;
    ties go to the earlier entry. `row` is ascending."""
    counts = np.asarray(visits, np.int64)
    top = int(counts.max(initial=0)) + 1  # stable sort by (row, descending visits)
    order = np.argsort(row * top + (top - 1 - counts), kind="stable")
    sorted_rows = row[order]
    rank = np.arange(order.size) - np.searchsorted(sorted_rows, sorted_rows, side="left")
    limit = cap if np.isscalar(cap) else np.asarray(cap)[sorted_rows]
    return np.sort(order[rank < limit])


@dataclass(frozen=True, eq=False)
class Frames:
    """Frames as rows: `rows` (MESSAGE), `relayed` True for piggybacked rows (a frame is its head row
    and the relayed rows after it), `q` the rows' Q-tables (None: no row carries one)."""

    rows: np.ndarray
    relayed: np.ndarray
    q: QTables | None = None

    @classmethod
    def own(cls, rows: np.ndarray, q: QTables | None = None) -> Frames:
        """One frame per row: each sender's own message."""
        return cls(rows, np.zeros(rows.size, dtype=bool), q)

    @cached_property
    def heads(self) -> np.ndarray:
        """Index of each frame's head row."""
        return np.flatnonzero(~self.relayed)

    @cached_property
    def sizes(self) -> np.ndarray:
        """Rows per frame."""
        return np.diff(np.append(self.heads, self.relayed.size))

    def relaying(self, heads: np.ndarray, relayed_rows: np.ndarray, counts: np.ndarray) -> Frames:
        """Frames whose heads are these rows of one-row frames (distinct, ascending), frame i with the
        next `counts[i]` rows of `relayed_rows` piggybacked (they travel without Q-tables)."""
        sizes = 1 + counts
        starts = np.cumsum(sizes) - sizes
        rows = np.empty(int(sizes.sum()), MESSAGE)
        relayed = np.ones(rows.size, dtype=bool)
        relayed[starts] = False
        put_rows(rows, starts, take_rows(self.rows, heads))
        put_rows(rows, relayed, relayed_rows)
        if self.q is None:
            return Frames(rows, relayed)
        q = self.q.of_rows(heads)
        return Frames(rows, relayed, QTables(starts[q.row], q.index, q.value, q.visits))
