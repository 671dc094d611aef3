"""Row-major int64 records and their conversion to columns."""

from __future__ import annotations

import numpy as np
import pytest

from radios.outcomes import Outcome
from radios.records import Table


def test_rows_update_in_place_and_become_labelled_columns():
    table = Table("node", "t_ns", "outcome")
    assert table.add((7, -1, Outcome.PENDING)) == 0
    assert table.add((8, 5, Outcome.DELIVERED)) == 1
    table.data[0 * table.width + table.index("outcome")] = Outcome.HARQ_EXHAUSTED
    table.extend([9, 6, Outcome.UE_REMOVED])
    columns = table.to_columns()
    assert columns["node"].tolist() == [7, 8, 9] and columns["node"].dtype == np.int64
    assert columns["outcome"].tolist() == ["harq exhausted", "delivered", "ue removed"]
    assert table.get(1, "t_ns") == 5 and len(table) == 3


def test_rows_of_the_wrong_width_are_refused():
    table = Table("a", "b")
    with pytest.raises(ValueError, match="2 fields"):
        table.add((1,))
    with pytest.raises(ValueError, match="2 fields"):
        table.extend([1, 2, 3])
    assert len(table) == 0
    assert table.to_columns()["a"].size == 0


def test_a_block_of_rows_appends_like_its_fields():
    table, same = Table("a", "b", "c"), Table("a", "b", "c")
    block = np.arange(12, dtype=np.int64).reshape(4, 3)
    table.add((-1, -2, -3))
    table.extend_rows(block)
    table.extend_rows(np.empty((0, 3), dtype=np.int64))
    same.add((-1, -2, -3))
    same.extend(block.ravel().tolist())
    assert table.data == same.data and len(table) == 5
    with pytest.raises(ValueError, match="3 fields"):
        table.extend_rows(np.zeros((2, 2), dtype=np.int64))


def test_columns_are_copies_independent_of_the_rows():
    table = Table("a", "b")
    table.add((1, 2))
    columns = table.to_columns()
    table.add((3, 4))  # the table can still grow: no buffer of it is kept
    table.data[0] = 9
    assert columns["a"].tolist() == [1] and columns["a"].flags.c_contiguous
