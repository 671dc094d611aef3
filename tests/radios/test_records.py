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


def test_columns_are_copies_independent_of_the_rows():
    table = Table("a", "b")
    table.add((1, 2))
    columns = table.to_columns()
    table.add((3, 4))  # the table can still grow: no buffer of it is kept
    table.data[0] = 9
    assert columns["a"].tolist() == [1] and columns["a"].flags.c_contiguous


def test_retired_rows_leave_the_table_and_the_others_keep_their_indices():
    table = Table("node", "outcome")
    for node in range(5):
        table.add((node, Outcome.PENDING))
    table.set(1, outcome=Outcome.DELIVERED)
    retired = table.retire(2)
    assert retired["node"].tolist() == [0, 1] and retired["outcome"].tolist() == [Outcome.PENDING, Outcome.DELIVERED]
    assert len(table) == 5 and table.first_row == 2 and table.add((5, Outcome.PENDING)) == 5
    table.set(3, outcome=Outcome.UE_REMOVED)
    assert table.get(3, "outcome") == Outcome.UE_REMOVED and table.column("node").tolist() == [2, 3, 4, 5]
    assert table.to_columns()["outcome"].tolist() == ["pending", "ue removed", "pending", "pending"]
    with pytest.raises(IndexError, match="row 1 was retired"):
        table.set(1, outcome=Outcome.PENDING)
    with pytest.raises(ValueError, match="cannot retire up to 7"):
        table.retire(7)
