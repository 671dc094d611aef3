"""Compact row-major records: one flat `array('q')` per table, appended a row at a time, updated in place.

A row is appended as one packed `struct` (a single copy, where `extend` converts field by field), and
its fields updated by name (`set(row, outcome=..., end_ns=...)`);
`to_columns()` returns a dict of numpy arrays that `pandas.DataFrame(...)` takes as it is (the radios
do not import pandas). Times not reached are -1; an `outcome` column becomes its labels. A long run may
`retire` the leading rows once they are final (summarised by their reader): rows keep their indices, and
the table holds only the rows after them.
"""

from __future__ import annotations

import struct
from array import array
from collections.abc import Iterable

import numpy as np

from radios.outcomes import OUTCOME_LABELS

UNSET = -1


class Table:
    """Rows of named int64 fields."""

    def __init__(self, *names: str) -> None:
        self.names = names
        self.width = len(names)
        self.data = array("q")  # the rows from `first_row` on
        self.first_row = 0  # rows before it were retired
        self._pack = struct.Struct(f"={self.width}q").pack
        self._column = {name: i for i, name in enumerate(names)}

    def __len__(self) -> int:
        """Rows ever added, retired or not."""
        return self.first_row + len(self.data) // self.width

    def index(self, name: str) -> int:
        """The column offset of `name` within a row."""
        return self.names.index(name)

    def add(self, values: tuple[int, ...]) -> int:
        """Append one row (values in column order); return its row index."""
        try:
            packed = self._pack(*values)
        except struct.error:
            if len(values) != self.width:
                raise ValueError(f"a row has {self.width} fields, got {len(values)}") from None
            raise
        row = len(self)
        self.data.frombytes(packed)
        return row

    def extend(self, flat_rows: Iterable[int]) -> None:
        """Append whole rows given as one flat sequence of fields."""
        before = len(self.data)
        self.data.extend(flat_rows)
        if len(self.data) % self.width:
            del self.data[before:]
            raise ValueError(f"rows of {self.width} fields expected")

    def get(self, row: int, name: str) -> int:
        """One field (of a row not retired)."""
        if row < self.first_row:
            raise IndexError(f"row {row} was retired")
        return self.data[(row - self.first_row) * self.width + self._column[name]]

    def set(self, row: int, **fields: int) -> None:
        """Update fields of one row (not retired) by name."""
        if row < self.first_row:
            raise IndexError(f"row {row} was retired")
        base = (row - self.first_row) * self.width
        for name, value in fields.items():
            self.data[base + self._column[name]] = value

    def to_columns(self) -> dict[str, np.ndarray]:
        """A copy of the rows not retired, as a dict of numpy columns."""
        out: dict[str, np.ndarray] = {}
        rows = self._rows()
        for i, name in enumerate(self.names):
            column = rows[:, i].copy()  # one strided copy, contiguous and independent of `data`
            out[name] = np.asarray(OUTCOME_LABELS, dtype=object)[column] if name == "outcome" else column
        return out

    def column(self, name: str) -> np.ndarray:
        """A view of one raw int64 column of the rows not retired (valid until the table changes)."""
        return self._rows()[:, self._column[name]]

    def retire(self, before_row: int) -> dict[str, np.ndarray]:
        """Drop the rows before `before_row` (they must no longer change); return them as raw int64 columns
        (an `outcome` column as its codes)."""
        if not self.first_row <= before_row <= len(self):
            raise ValueError(f"rows {self.first_row} to {len(self)} are held, cannot retire up to {before_row}")
        cut = (before_row - self.first_row) * self.width
        rows = np.frombuffer(self.data[:cut], dtype=np.int64).reshape(-1, self.width)
        del self.data[:cut]
        self.first_row = before_row
        return {name: rows[:, i] for i, name in enumerate(self.names)}

    def _rows(self) -> np.ndarray:
        return np.frombuffer(self.data, dtype=np.int64).reshape(-1, self.width) if self.data \
            else np.empty((0, self.width), dtype=np.int64)
