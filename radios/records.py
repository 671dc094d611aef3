"""Compact columnar records: int64 columns in `array('q')`, appended by row, updated in place.

`to_columns()` returns a dict of numpy arrays that `pandas.DataFrame(...)` takes as it is (the radios
do not import pandas). Times not reached are -1.
"""

from __future__ import annotations

from array import array

import numpy as np

from radios.outcomes import OUTCOME_LABELS

UNSET = -1


class Table:
    """Named int64 columns; `col(name)` gives the live array for fast in-place updates."""

    def __init__(self, *names: str) -> None:
        self.names = names
        self._cols = {name: array("q") for name in names}
        self._order = tuple(self._cols.values())

    def __len__(self) -> int:
        return len(self._order[0])

    def col(self, name: str) -> array:
        """The live column `name`."""
        return self._cols[name]

    def add(self, *values: int) -> int:
        """Append one row (values in column order); return its row index."""
        row = len(self._order[0])
        for column, value in zip(self._order, values, strict=True):
            column.append(value)
        return row

    def to_columns(self) -> dict[str, np.ndarray]:
        """A copy as numpy arrays; an `outcome` column is turned into its labels."""
        out: dict[str, np.ndarray] = {}
        for name, column in self._cols.items():
            values = np.frombuffer(column, dtype=np.int64).copy() if len(column) else np.empty(0, np.int64)
            out[name] = np.asarray(OUTCOME_LABELS, dtype=object)[values] if name == "outcome" else values
        return out
