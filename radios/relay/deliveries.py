"""The per-message delivery records, written in blocks, one array per column.

A delivered pull response carries tens of messages, each a row of the delivery table. Writing those
rows field by field when the response arrives costs more than the rest of the delivery; instead the
response is noted as its served rows (`radios.relay.entries`) and its rows are built with numpy, in arrival order, once
`BLOCK_MESSAGES` messages wait or whenever the table is read. The table only grows, so it is kept by
column (each an `array('q')`): a block appends to each column with one copy, and reading a column is
one contiguous copy. It reads like a `radios.records.Table` (`names`, `width`, `len`, `get`,
`to_columns`).

Every pull returns every fresh message of its area, so the table grows as vehicles² a second (ten
million rows, 650 MB, in 400 s of the merge scenario's V2N fleet at 1400 veh/h). Each row's age at
delivery is summarised as the rows are written (`radios.durations.DurationSummary`), and `keep_rows=False`
keeps only that and which stored messages reached some receiver (one row per message per block, until
`take_reached` hands them on); `ages` and `reached` read the same either way.
"""

from __future__ import annotations

from array import array

import numpy as np

from radios.durations import DurationSummary
from radios.relay import entries

BLOCK_MESSAGES = 1 << 16

COLUMNS = ("receiver", "sender", "pull_id", "push_ns", "server_ns", "served_ns", "pull_ns", "delivered_ns")
_PER_RESPONSE = [COLUMNS.index(c) for c in ("receiver", "pull_id", "served_ns", "pull_ns", "delivered_ns")]
_PER_MESSAGE = [(COLUMNS.index("sender"), entries.SENDER), (COLUMNS.index("push_ns"), entries.SERVED_PUSH_NS),
                (COLUMNS.index("server_ns"), entries.SERVED_SERVER_NS)]
_SENDER, _PUSH_NS, _DELIVERED_NS = COLUMNS.index("sender"), COLUMNS.index("push_ns"), COLUMNS.index("delivered_ns")


def _append(column: array, values: np.ndarray) -> None:
    if values.size:
        column.frombytes(memoryview(np.ascontiguousarray(values, dtype=np.int64)).cast("B"))


def _int64(column: array) -> np.ndarray:
    return np.frombuffer(column, dtype=np.int64) if column else np.empty(0, dtype=np.int64)


def _pairs(sender: np.ndarray, push_ns: np.ndarray) -> np.ndarray:
    """The distinct (sender, push_ns) rows, n x 2, sorted: one 1-D sort of a key that orders as the pairs
    (a sender's messages are pushed within the run, so the span of push_ns times the senders fits int64)."""
    pairs = np.empty((0, 2), dtype=np.int64)
    if sender.size:
        low = push_ns.min()
        span = int(push_ns.max()) - int(low) + 1
        if max(int(sender.max()), -int(sender.min())) >= np.iinfo(np.int64).max // span:
            raise OverflowError(f"senders {sender.min()}..{sender.max()} over a push span of {span} ns overflow "
                                "an int64 key")
        key = np.unique(sender * span + (push_ns - low))
        pairs = np.stack([key // span, key % span + low], axis=1)
    return pairs


class DeliveryRows:
    """One row per delivered message: (receiver, sender, pull_id, push_ns, server_ns, served_ns, pull_ns,
    delivered_ns), and the summary of their ages; with `keep_rows=False`, only that summary and the messages
    that reached someone."""

    names = COLUMNS
    width = len(COLUMNS)

    def __init__(self, keep_rows: bool = True) -> None:
        self.keep_rows = keep_rows
        self._columns = [array("q") for _ in COLUMNS] if keep_rows else []
        self._ages = DurationSummary()  # of delivered_ns - push_ns over the rows written
        self._written = 0
        self._taken = 0  # rows whose messages `take_reached` handed on (with the rows)
        self._reached: list[np.ndarray] = []  # per block, its distinct (sender, push_ns) (only without the rows)
        self._waiting: list[tuple[int, int, int, int, int]] = []
        self._messages: list[np.ndarray] = []
        self._count = 0

    def add(self, receiver: int, pull_id: int, served_ns: int, pull_ns: int, delivered_ns: int,
            messages: np.ndarray) -> None:
        """Note a delivered response and the messages it carried (its served rows, kept as given)."""
        self._waiting.append((receiver, pull_id, served_ns, pull_ns, delivered_ns))
        self._messages.append(messages)
        self._count += len(messages)
        if self._count >= BLOCK_MESSAGES:
            self._write()

    def __len__(self) -> int:
        return self._written + self._count

    def get(self, row: int, name: str) -> int:
        """One field (for tests and reports)."""
        self._write()
        return self._rows()[COLUMNS.index(name)][row]

    def to_columns(self) -> dict[str, np.ndarray]:
        """A copy as a dict of numpy columns."""
        self._write()
        return {name: _int64(column).copy() for name, column in zip(COLUMNS, self._rows(), strict=True)}

    def ages(self) -> DurationSummary:
        """The summary of every row's age at delivery, delivered_ns - push_ns."""
        self._write()
        return self._ages

    def reached(self) -> np.ndarray:
        """The distinct messages delivered to some receiver, as sorted (sender, push_ns) rows (n x 2); without
        the rows, only those not handed on by `take_reached` yet."""
        self._write()
        if self.keep_rows:
            return _pairs(_int64(self._columns[_SENDER]), _int64(self._columns[_PUSH_NS]))
        reached = np.concatenate([np.empty((0, 2), np.int64), *self._reached])
        return _pairs(reached[:, 0], reached[:, 1])

    def take_reached(self) -> np.ndarray:
        """The distinct messages delivered to some receiver in the rows written since the last call, as sorted
        (sender, push_ns) rows (n x 2); without the rows, no longer kept here."""
        self._write()
        if self.keep_rows:
            since, self._taken = self._taken, self._written
            return _pairs(_int64(self._columns[_SENDER])[since:], _int64(self._columns[_PUSH_NS])[since:])
        reached = self.reached()
        self._reached = []
        return reached

    def _rows(self) -> list[array]:
        if not self.keep_rows:
            raise ValueError("record_deliveries=False keeps no delivery rows, only their ages and the "
                             "messages that reached someone")
        return self._columns

    def _write(self) -> None:
        """Append the waiting responses' rows in one block."""
        if not self._waiting:
            return
        messages = np.concatenate([np.empty((0, 4), dtype=np.int64), *self._messages])
        counts = np.fromiter(map(len, self._messages), dtype=np.int64, count=len(self._messages))
        per_response = np.array(self._waiting, dtype=np.int64).reshape(-1, len(_PER_RESPONSE))
        push_ns = messages[:, entries.SERVED_PUSH_NS]
        delivered_ns = np.repeat(per_response[:, _PER_RESPONSE.index(_DELIVERED_NS)], counts)
        self._ages.add(delivered_ns - push_ns)
        self._written += len(messages)
        if self.keep_rows:
            for column, field in _PER_MESSAGE:
                _append(self._columns[column], messages[:, field])
            for j, column in enumerate(_PER_RESPONSE):
                _append(self._columns[column], np.repeat(per_response[:, j], counts))
        else:
            self._reached.append(_pairs(messages[:, entries.SENDER], push_ns))
        self._waiting.clear()
        self._messages.clear()
        self._count = 0
