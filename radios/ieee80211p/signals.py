"""Interference bookkeeping: the signal every recent frame puts at every node, as dense arrays.

One row per frame on air (or recently so), one column per station (a node on the medium, by its index):
arrival time and received power at that node, and the node's status for that frame (a `Reason` once
decided, or one of the internal LOCKED / SENDER markers). The signal lasts the frame's airtime at every
node. Each row knows the rows it overlaps in time somewhere. A row is released once no undecided
reception can overlap it, and reused.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from radios.ieee80211p.frames import Frame, Reason

NONE = 0  # the node is not within range of this frame
LOCKED = 9  # the node is synchronised on this frame (tentative until the frame's end)
SENDER = 10  # the node is this frame's transmitter
LOCKING = Reason.SINR  # statuses >= this keep the node busy for the frame's duration (locked or sending)


@dataclass(slots=True)
class Transmission:
    """A frame on air: what its row holds besides the dense columns."""

    frame: Frame
    start_ns: int
    airtime_ns: int
    last_end_ns: int  # the frame's end at its farthest receiver
    serial: int  # transmission counter: which rows are older
    receivers: np.ndarray  # stations within range, sender excluded
    receiver_ids: np.ndarray  # their node ids
    distance_m: np.ndarray
    delay_ns: np.ndarray
    arrival_ns: np.ndarray
    power_mw: np.ndarray
    overlapping: list[int]  # rows whose signals overlap this one in time somewhere
    finalized: bool = False


class SignalTable:
    """Rows of per-node signals for the frames on air; grows in rows and columns on demand."""

    def __init__(self, n_stations: int, n_rows: int = 16) -> None:
        self.arrival_ns = np.zeros((n_rows, n_stations), np.int64)
        self.power_mw = np.zeros((n_rows, n_stations))
        self.status = np.zeros((n_rows, n_stations), np.int8)
        self.airtime_ns = np.zeros(n_rows, np.int64)
        self.tx: list[Transmission | None] = [None] * n_rows
        self.active: list[int] = []  # rows in use, oldest first
        self._free = list(range(n_rows - 1, -1, -1))
        self._rows: np.ndarray | None = None
        self._serial = 0

    @property
    def n_stations(self) -> int:
        return self.status.shape[1]

    def rows(self) -> np.ndarray:
        """The rows in use, as an index array."""
        if self._rows is None:
            self._rows = np.array(self.active, np.int64)
        return self._rows

    def open(self, frame: Frame, sender: int, start_ns: int, airtime_ns: int, receivers: np.ndarray,
             receiver_ids: np.ndarray, distance_m: np.ndarray, delay_ns: np.ndarray, power_mw: np.ndarray,
             last_end_ns: int) -> int:
        """A row for a frame going on air now; the decider fills in the receivers' statuses."""
        if not self._free:
            self._grow_rows()
        row = self._free.pop()
        arrival_ns = delay_ns + start_ns
        self.status[row] = NONE
        self.power_mw[row] = 0.0
        self.arrival_ns[row, receivers] = arrival_ns
        self.power_mw[row, receivers] = power_mw
        self.arrival_ns[row, sender] = start_ns
        self.status[row, sender] = SENDER
        self.airtime_ns[row] = airtime_ns
        overlapping = []
        for other in self.active:
            tx = self.tx[other]
            if tx.last_end_ns > start_ns:
                tx.overlapping.append(row)
                overlapping.append(other)
        self.tx[row] = Transmission(frame, start_ns, airtime_ns, last_end_ns, self._serial, receivers,
                                    receiver_ids, distance_m, delay_ns, arrival_ns, power_mw, overlapping)
        self._serial += 1
        self.active.append(row)
        self._rows = None
        return row

    def release_before(self, frontier_ns: int) -> None:
        """Release the finalized rows whose signals ended everywhere at or before frontier_ns."""
        done = [r for r in self.active if self.tx[r].finalized and self.tx[r].last_end_ns <= frontier_ns]
        if not done:
            return
        for r in done:
            for other in self.tx[r].overlapping:
                other_tx = self.tx[other]
                if other_tx is not None and r in other_tx.overlapping:
                    other_tx.overlapping.remove(r)
            self.tx[r] = None
        self.active = [r for r in self.active if self.tx[r] is not None]
        self._free.extend(done)
        self._rows = None

    def undecided_since_ns(self, now_ns: int) -> int:
        """The earliest start of a frame whose receptions are not decided yet (now if none)."""
        return min([now_ns] + [self.tx[r].start_ns for r in self.active if not self.tx[r].finalized])

    def oldest_serial(self) -> int:
        """Serial of the oldest row in use (the next serial if none)."""
        return self.tx[self.active[0]].serial if self.active else self._serial

    def next_serial(self) -> int:
        return self._serial

    def grow_stations(self, n_stations: int) -> None:
        extra = n_stations - self.n_stations
        for name in ("arrival_ns", "power_mw", "status"):
            setattr(self, name, np.pad(getattr(self, name), ((0, 0), (0, extra))))

    def _grow_rows(self) -> None:
        old = self.status.shape[0]
        for name in ("arrival_ns", "power_mw", "status"):
            setattr(self, name, np.pad(getattr(self, name), ((0, old), (0, 0))))
        self.airtime_ns = np.pad(self.airtime_ns, (0, old))
        self.tx.extend([None] * old)
        self._free.extend(range(2 * old - 1, old - 1, -1))
