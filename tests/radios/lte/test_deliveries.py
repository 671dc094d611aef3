"""Delivery rows written in blocks: the same table as row by row, whenever it is read."""

from __future__ import annotations

import numpy as np

from radios.lte import deliveries
from radios.lte.deliveries import COLUMNS, DeliveryRows
from radios.relay import StoredMessage


def _messages(k: int, n: int) -> tuple[StoredMessage, ...]:
    return tuple(StoredMessage(100 * k + i, 10 * k + i, 10 * k + i + 3, b"x") for i in range(n))


def _row_by_row(responses) -> list[int]:
    return [field for (receiver, pull_id, served, pull, delivered, messages) in responses for m in messages
            for field in (receiver, m.sender, pull_id, m.push_ns, m.server_ns, served, pull, delivered)]


def test_rows_follow_the_responses_in_order_across_blocks(monkeypatch):
    monkeypatch.setattr(deliveries, "BLOCK_MESSAGES", 5)  # several blocks, one response spanning a boundary
    responses = [(k, 1000 + k, 50 + k, 20 + k, 60 + k, _messages(k, k % 4)) for k in range(12)]
    rows = DeliveryRows()
    for response in responses[:7]:
        rows.add(*response)
    assert rows.table.data.tolist() == _row_by_row(responses[:7])  # read between blocks
    for response in responses[7:]:
        rows.add(*response)
    assert rows.table.data.tolist() == _row_by_row(responses)
    assert rows.table.names == COLUMNS and len(rows.table) == sum(k % 4 for k in range(12))


def test_an_empty_log_reads_as_an_empty_table():
    rows = DeliveryRows()
    rows.add(1, 2, 3, 4, 5, ())
    columns = rows.table.to_columns()
    assert list(columns) == list(COLUMNS) and all(c.size == 0 and c.dtype == np.int64 for c in columns.values())
