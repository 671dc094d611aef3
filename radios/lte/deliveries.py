"""The per-message delivery records, written in blocks.

A delivered pull response carries tens of messages, each a row of the delivery table. Writing those
rows field by field when the response arrives costs more than the rest of the delivery; instead the
response is noted as one tuple and its rows are built with numpy, in arrival order, once
`BLOCK_MESSAGES` messages wait or whenever the table is read. The table is the same either way.
"""

from __future__ import annotations

from itertools import chain
from operator import itemgetter

import numpy as np

from radios.records import Table
from radios.relay import StoredMessage

BLOCK_MESSAGES = 1 << 16

COLUMNS = ("receiver", "sender", "pull_id", "push_ns", "server_ns", "served_ns", "pull_ns", "delivered_ns")
_PER_RESPONSE = [COLUMNS.index(c) for c in ("receiver", "pull_id", "served_ns", "pull_ns", "delivered_ns")]
_PER_MESSAGE = [(COLUMNS.index(c), itemgetter(i)) for i, c in enumerate(("sender", "push_ns", "server_ns"))]


class DeliveryRows:
    """One row per delivered message: (receiver, sender, pull_id, push_ns, server_ns, served_ns, pull_ns,
    delivered_ns)."""

    def __init__(self) -> None:
        self._table = Table(*COLUMNS)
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

    @property
    def table(self) -> Table:
        """The rows of every response delivered so far."""
        if self._waiting:
            self._write()
        return self._table

    def _write(self) -> None:
        """Append the waiting responses' rows in one block."""
        messages = list(chain.from_iterable(self._messages))
        rows = np.empty((len(messages), len(COLUMNS)), dtype=np.int64)
        for column, field in _PER_MESSAGE:
            rows[:, column] = np.fromiter(map(field, messages), dtype=np.int64, count=len(messages))
        counts = np.fromiter(map(len, self._messages), dtype=np.int64, count=len(self._messages))
        rows[:, _PER_RESPONSE] = np.repeat(np.array(self._waiting, dtype=np.int64).reshape(-1, 5), counts, axis=0)
        self._table.extend_rows(rows)
        self._waiting.clear()
        self._messages.clear()
        self._count = 0
