"""The per-message delivery records, written in blocks, one array per column.

A delivered pull response carries tens of messages, each a row of the delivery table. Writing those
rows field by field when the response arrives costs more than the rest of the delivery; instead the
response is noted as one tuple and its rows are built with numpy, in arrival order, once
`BLOCK_MESSAGES` messages wait or whenever the table is read. The table only grows, so it is kept by
column (each an `array('q')`): a block appends to each column with one copy, and reading a column is
one contiguous copy. It reads like a `radios.records.Table` (`names`, `width`, `len`, `get`,
`to_columns`).
"""

from __future__ import annotations

from array import array
from itertools import chain
from operator import itemgetter

import numpy as np

from radios.relay.server import StoredMessage

BLOCK_MESSAGES = 1 << 16

COLUMNS = ("receiver", "sender", "pull_id", "push_ns", "server_ns", "served_ns", "pull_ns", "delivered_ns")
_PER_RESPONSE = [COLUMNS.index(c) for c in ("receiver", "pull_id", "served_ns", "pull_ns", "delivered_ns")]
_PER_MESSAGE = [(COLUMNS.index(c), itemgetter(i)) for i, c in enumerate(("sender", "push_ns", "server_ns"))]


def _append(column: array, values: np.ndarray) -> None:
    if values.size:
        column.frombytes(memoryview(np.ascontiguousarray(values, dtype=np.int64)).cast("B"))


class DeliveryRows:
    """One row per delivered message: (receiver, sender, pull_id, push_ns, server_ns, served_ns, pull_ns,
    delivered_ns)."""

    names = COLUMNS
    width = len(COLUMNS)

    def __init__(self) -> None:
        self._columns = [array("q") for _ in COLUMNS]
        self._waiting: list[tuple[int, int, int, int, int]] = []
        self._messages: list[tuple[StoredMessage, ...]] = []
        self._count = 0

    def add(self, receiver: int, pull_id: int, served_ns: int, pull_ns: int, delivered_ns: int,
            messages: tuple[StoredMessage, ...]) -> None:
        """Note a delivered response and the messages it carried (kept as given: pass a tuple)."""
        self._waiting.append((receiver, pull_id, served_ns, pull_ns, delivered_ns))
        self._messages.append(messages)
        self._count += len(messages)
        if self._count >= BLOCK_MESSAGES:
            self._write()

    def __len__(self) -> int:
        return len(self._columns[0]) + self._count

    def get(self, row: int, name: str) -> int:
        """One field (for tests and reports)."""
        self._write()
        return self._columns[COLUMNS.index(name)][row]

    def to_columns(self) -> dict[str, np.ndarray]:
        """A copy as a dict of numpy columns."""
        self._write()
        return {name: np.frombuffer(column, dtype=np.int64).copy() if column else np.empty(0, dtype=np.int64)
                for name, column in zip(COLUMNS, self._columns, strict=True)}

    def _write(self) -> None:
        """Append the waiting responses' rows in one block."""
        if not self._waiting:
            return
        messages = list(chain.from_iterable(self._messages))
        n = len(messages)
        for column, field in _PER_MESSAGE:
            _append(self._columns[column], np.fromiter(map(field, messages), dtype=np.int64, count=n))
        counts = np.fromiter(map(len, self._messages), dtype=np.int64, count=len(self._messages))
        per_response = np.array(self._waiting, dtype=np.int64).reshape(-1, len(_PER_RESPONSE))
        for j, column in enumerate(_PER_RESPONSE):
            _append(self._columns[column], np.repeat(per_response[:, j], counts))
        self._waiting.clear()
        self._messages.clear()
        self._count = 0
