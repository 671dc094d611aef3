"""Delivery rows written in blocks: the same table as row by row, whenever it is read."""

from __future__ import annotations

import numpy as np
import pytest

from radios.records import Table
from radios.relay import deliveries
from radios.relay.deliveries import COLUMNS, DeliveryRows


def _messages(k: int, n: int) -> np.ndarray:
    """Served rows (sender, push_ns, server_ns, relayed_by) of `n` messages."""
    return np.array([(100 * k + i, 10 * k + i, 10 * k + i + 3, -1) for i in range(n)], dtype=np.int64).reshape(-1, 4)


def _row_by_row(responses) -> dict[str, np.ndarray]:
    table = Table(*COLUMNS)
    for receiver, pull_id, served, pull, delivered, messages in responses:
        for sender, push_ns, server_ns, _ in messages.tolist():
            table.add((receiver, sender, pull_id, push_ns, server_ns, served, pull, delivered))
    return table.to_columns()


def _same(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> bool:
    return list(a) == list(b) and all(a[k].dtype == b[k].dtype and np.array_equal(a[k], b[k]) for k in a)


def test_rows_follow_the_responses_in_order_across_blocks(monkeypatch):
    monkeypatch.setattr(deliveries, "BLOCK_MESSAGES", 5)  # several blocks, one response spanning a boundary
    responses = [(k, 1000 + k, 50 + k, 20 + k, 200 + k, _messages(k, k % 4)) for k in range(12)]
    rows = DeliveryRows()
    for response in responses[:7]:
        rows.add(*response)
    assert _same(rows.to_columns(), _row_by_row(responses[:7]))  # read between blocks
    for response in responses[7:]:
        rows.add(*response)
    assert len(rows) == sum(k % 4 for k in range(12))
    assert _same(rows.to_columns(), _row_by_row(responses))
    assert rows.get(0, "sender") == 100 and rows.get(len(rows) - 1, "delivered_ns") == 211
    assert rows.names == COLUMNS and rows.width == len(COLUMNS)


def test_an_empty_log_reads_as_an_empty_table():
    rows = DeliveryRows()
    rows.add(1, 2, 3, 4, 5, _messages(0, 0))
    assert len(rows) == 0
    assert _same(rows.to_columns(), Table(*COLUMNS).to_columns())


def test_without_the_rows_the_ages_and_the_messages_reached_are_the_tables(monkeypatch):
    monkeypatch.setattr(deliveries, "BLOCK_MESSAGES", 5)
    repeated = _messages(1, 3)  # the same messages delivered to several receivers, in several blocks
    responses = [(k, 1000 + k, 50 + k, 20 + k, 200 + k, repeated if k % 3 == 0 else _messages(k, k % 4))
                 for k in range(12)]
    full, compact = DeliveryRows(), DeliveryRows(keep_rows=False)
    for response in responses:
        full.add(*response)
        compact.add(*response)
    table = _row_by_row(responses)
    assert len(compact) == len(full) == len(table["sender"])
    for rows in (full, compact):
        ages = table["delivered_ns"] - table["push_ns"]
        summary = rows.ages()
        assert (summary.count, summary.sum_ns, summary.min_ns, summary.max_ns) == (
            ages.size, ages.sum(), ages.min(), ages.max())
        pairs = {(int(s), int(p)) for s, p in zip(table["sender"], table["push_ns"], strict=True)}
        assert rows.reached().tolist() == sorted(map(list, pairs))
    with pytest.raises(ValueError, match="record_deliveries=False"):
        compact.to_columns()


@pytest.mark.parametrize("keep_rows", [True, False])
def test_the_messages_reached_are_handed_on_once_each_block(monkeypatch, keep_rows):
    monkeypatch.setattr(deliveries, "BLOCK_MESSAGES", 5)
    rows = DeliveryRows(keep_rows=keep_rows)
    rows.add(0, 1, 50, 20, 200, _messages(1, 3))
    first = rows.take_reached()
    rows.add(1, 2, 51, 21, 201, np.concatenate([_messages(2, 2), _messages(1, 1)]))
    second = rows.take_reached()
    assert first.tolist() == [[100, 10], [101, 11], [102, 12]]
    assert second.tolist() == [[100, 10], [200, 20], [201, 21]]
    assert rows.take_reached().size == 0
