"""What each vehicle knows of the others: the latest message it received from every sender.

A dense receiver x sender table over learner slots (a fleet on this merge holds about a
hundred vehicles, so a few 100 x 100 arrays beat any dict). A delivery writes one cell per
(receiver, sender) and only if its timestamp is newer than what the receiver already holds,
so stale or duplicate copies (the same message over 802.11p and through a relay) never
overwrite fresher knowledge. Everything a vehicle uses about another vehicle comes from here.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np

#: The float fields of a message kept per (receiver, sender), in this order.
FIELDS = ("x_m", "y_m", "speed_m_s", "reward", "learning_rate", "discount_factor")
X, Y, SPEED, REWARD, LEARNING_RATE, DISCOUNT = range(len(FIELDS))
NEVER = -1


class Route(IntEnum):
    """How a message reached its receiver (its `path` in the tables)."""

    DIRECT_80211P = 0
    CELLULAR = 1
    RELAYED = 2
    ORACLE = 3


class Knowledge:
    """Latest received message per (receiver slot, sender slot)."""

    def __init__(self, capacity: int = 16) -> None:
        self.timestamp_ns = np.full((capacity, capacity), NEVER, dtype=np.int64)
        self.arrival_ns = np.full((capacity, capacity), NEVER, dtype=np.int64)
        self.road = np.zeros((capacity, capacity), dtype=np.int8)
        self.path = np.zeros((capacity, capacity), dtype=np.int8)
        self.values = np.zeros((len(FIELDS), capacity, capacity))
        # Scratch of `newest`, flat over cells, back at NEVER / -1 between calls.
        self._newest_ns = np.full(capacity * capacity, NEVER, dtype=np.int64)
        self._newest_at = np.full(capacity * capacity, -1, dtype=np.intp)

    @property
    def capacity(self) -> int:
        return self.timestamp_ns.shape[0]

    def ensure(self, capacity: int) -> None:
        """Grow the table to hold `capacity` slots (existing knowledge kept)."""
        old = self.capacity
        if capacity <= old:
            return
        pad = ((0, capacity - old), (0, capacity - old))
        self.timestamp_ns = np.pad(self.timestamp_ns, pad, constant_values=NEVER)
        self.arrival_ns = np.pad(self.arrival_ns, pad, constant_values=NEVER)
        self.road = np.pad(self.road, pad)
        self.path = np.pad(self.path, pad)
        self.values = np.pad(self.values, ((0, 0), *pad))
        self._newest_ns = np.full(capacity * capacity, NEVER, dtype=np.int64)
        self._newest_at = np.full(capacity * capacity, -1, dtype=np.intp)

    def forget(self, slots: np.ndarray) -> None:
        """A slot changes hands: nothing known by it, nothing known about it."""
        for table in (self.timestamp_ns, self.arrival_ns):
            table[slots, :] = NEVER
            table[:, slots] = NEVER

    def store(self, receivers: np.ndarray, senders: np.ndarray, timestamp_ns: np.ndarray, arrival_ns: np.ndarray,
              road: np.ndarray, path: np.ndarray, values: np.ndarray) -> None:
        """Record deliveries: row j says receiver[j] got sender[j]'s message of timestamp_ns[j].

        `values` is (len(FIELDS), m). Per cell the newest timestamp wins, whatever the order given.
        """
        receivers, senders = np.asarray(receivers, dtype=np.intp), np.asarray(senders, dtype=np.intp)
        kept = self.newest(receivers, senders, timestamp_ns)
        self.write(receivers[kept], senders[kept], np.asarray(timestamp_ns)[kept], np.asarray(arrival_ns)[kept],
                   np.asarray(road)[kept], np.asarray(path)[kept], np.asarray(values)[:, kept])

    def newest(self, receivers: np.ndarray, senders: np.ndarray, timestamp_ns: np.ndarray) -> np.ndarray:
        """Positions (ascending) of the deliveries that `store` writes: per (receiver, sender) cell the newest
        of the batch (of equal timestamps, the last given), if newer than what the cell holds. Running maxima
        over the cells (`np.maximum.at` into two scratch tables, reset after), no sort."""
        cell = np.asarray(receivers, dtype=np.intp) * self.capacity + np.asarray(senders, dtype=np.intp)
        timestamp_ns = np.asarray(timestamp_ns, dtype=np.int64)
        order = np.flatnonzero(timestamp_ns > self.timestamp_ns.take(cell))
        np.maximum.at(self._newest_ns, cell[order], timestamp_ns[order])
        order = order[timestamp_ns[order] == self._newest_ns[cell[order]]]
        np.maximum.at(self._newest_at, cell[order], order)
        touched = cell[order]  # every cell the first pass raised holds one of these
        order = order[self._newest_at[touched] == order]
        self._newest_ns[touched] = NEVER
        self._newest_at[touched] = -1
        return order

    def write(self, receivers: np.ndarray, senders: np.ndarray, timestamp_ns: np.ndarray, arrival_ns: np.ndarray,
              road: np.ndarray, path: np.ndarray, values: np.ndarray) -> None:
        """Overwrite distinct cells (e.g. those `newest` chose) with these messages; `values` is (len(FIELDS), m)."""
        cap = self.capacity
        cell = np.asarray(receivers, dtype=np.intp) * cap + np.asarray(senders, dtype=np.intp)
        # (flat cell indices into the C-ordered tables: put/take beat 2-D fancy indexing)
        self.timestamp_ns.put(cell, timestamp_ns)
        self.arrival_ns.put(cell, arrival_ns)
        self.road.put(cell, road)
        self.path.put(cell, path)
        self.values.reshape(len(FIELDS), cap * cap)[:, cell] = values

    def fresh(self, rows: np.ndarray, now_ns: int, freshness_ns: int) -> np.ndarray:
        """(len(rows), capacity) mask: known, and generated at most `freshness_ns` ago."""
        ts = self.timestamp_ns[rows]
        return (ts != NEVER) & (now_ns - ts <= freshness_ns)

    def received_since(self, rows: np.ndarray, since_ns: np.ndarray) -> np.ndarray:
        """(len(rows), capacity) mask: the latest message arrived after `since_ns[row]`."""
        return self.arrival_ns[rows] > np.asarray(since_ns)[:, None]
