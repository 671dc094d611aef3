"""The PHY of every node on the channel (Veins' PhyLayer80211p with its Decider80211p): the signals in the
air at each node (`signals`), which frame each locks on and whether it decodes it (`decider`), and when
the medium is busy at each (`cca`).

The medium hands it each transmission as it goes on air and each frame's end; it answers with the
statuses of the receptions and where the medium turned busy, which the medium passes to the MAC. Each
piece of state has one writer: the signal table's rows are opened and released here, the reception
statuses are the decider's, the busy summary is the carrier sense's.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from radios.ieee80211p.cca import BusyChange, ChannelSensing
from radios.ieee80211p.decider import Decider
from radios.ieee80211p.draws import DrawAhead
from radios.ieee80211p.frames import Frame
from radios.ieee80211p.signals import SignalTable, Transmission

RELEASE_AT_ROWS = 8  # release old signal rows once this many are in use


class OnAir(NamedTuple):
    """A transmission just registered: its signal row, where the medium turned busy, and the nodes whose
    busy time still to come was withdrawn (their carrier sense is recomputed once the MAC has seen `busy`)."""

    row: int
    busy: BusyChange
    withdrawn: np.ndarray


class Decoded(NamedTuple):
    """A frame's receptions decided at its end: the transmission, each in-range receiver's status, the
    receivers that locked on it (indices into its receivers), their SINR and which of those decoded it."""

    tx: Transmission
    status: np.ndarray
    locked: np.ndarray
    sinr: np.ndarray
    ok: np.ndarray


class Receivers:
    """Signals, reception decisions and carrier sense of every station."""

    def __init__(self, n_stations: int, rate_mbps: float, sensitivity_mw: float, noise_mw: float,
                 cca_threshold_mw: float, rng: DrawAhead) -> None:
        self.table = SignalTable(n_stations)
        self.sensing = ChannelSensing(self.table, cca_threshold_mw)
        self.decider = Decider(self.table, rate_mbps, sensitivity_mw, noise_mw, rng)

    def join(self, station: int) -> None:
        """A node joins: no lock, idle, nothing sensed yet."""
        self.decider.reset(station)
        self.sensing.start(station)

    def leave(self, station: int, now_ns: int) -> int:
        """A node leaves: its receptions not decided yet end with NODE_REMOVED. Returns its busy time."""
        busy_ns = self.sensing.busy_ns(station, now_ns)
        self.decider.abandon(station, now_ns)
        return busy_ns

    def busy_ns(self, station: int, now_ns: int) -> int:
        """Busy time the node has sensed up to now."""
        return self.sensing.busy_ns(station, now_ns)

    def transmit(self, frame: Frame, sender: int, now_ns: int, airtime_ns: int, rx: np.ndarray,
                 receiver_ids: np.ndarray, distance_m: np.ndarray, delay_ns: np.ndarray, power_mw: np.ndarray,
                 last_end_ns: int) -> OnAir:
        """A frame goes on air now from `sender`, reaching the in-range stations `rx` with these delays and
        powers: lock the idle receivers on it and mark the medium busy where it is."""
        withdrawn = self.decider.transmit(sender, now_ns, airtime_ns)
        row = self.table.open(frame, sender, now_ns, airtime_ns, rx, receiver_ids, distance_m, delay_ns,
                              power_mw, last_end_ns)
        arrival_ns = self.table.tx[row].arrival_ns
        locks, taken_over = self.decider.arrive(row, rx, arrival_ns, airtime_ns, power_mw)
        busy = self.sensing.mark_busy(*self.sensing.made_busy(row, sender, rx, arrival_ns, airtime_ns, power_mw,
                                                              locks, now_ns), now_ns)
        return OnAir(row, busy, np.concatenate((taken_over, (sender,))) if withdrawn else taken_over)

    def recompute(self, nodes: np.ndarray, now_ns: int) -> None:
        """Carrier sense at these nodes after busy time still to come was withdrawn there."""
        self.sensing.retract(nodes, now_ns)

    def end_of_frame(self, row: int, now_ns: int) -> Decoded:
        """The frame of `row` has ended at its farthest receiver: decide every reception."""
        t = self.table
        tx = t.tx[row]
        assert tx is not None
        status, locked, sinr, ok = self.decider.decode(row, tx.receivers, tx.arrival_ns, tx.power_mw,
                                                       len(tx.frame.payload))
        tx.finalized = True
        if len(t.active) >= RELEASE_AT_ROWS:
            t.release_before(t.undecided_since_ns(now_ns))
        return Decoded(tx, status, locked, sinr, ok)

    def release(self, now_ns: int) -> None:
        """Release the rows no undecided reception can overlap."""
        self.table.release_before(self.table.undecided_since_ns(now_ns))

    def oldest_serial(self) -> int:
        """Serial of the oldest row in use (a station whose node left can be reused once every row that may
        hold it is released)."""
        return self.table.oldest_serial()

    def next_serial(self) -> int:
        """The serial the next transmission's row will have."""
        return self.table.next_serial()

    @property
    def n_stations(self) -> int:
        return self.table.n_stations

    def grow(self, n_stations: int) -> None:
        self.table.grow_stations(n_stations)
        self.sensing.grow(n_stations)
        self.decider.grow(n_stations)
