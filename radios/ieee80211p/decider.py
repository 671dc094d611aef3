"""Reception decisions: which frame each receiver locks on, and whether it decodes it (Veins' Decider80211p).

At a frame's arrival a receiver that is neither transmitting nor locked locks on it if its power is at
or above the sensitivity; later overlapping frames are interference only (no capture). At the frame's
end the receiver takes the minimum SINR over the frame after its preamble (exact: the interference is
piecewise constant and only rises when another signal arrives) and draws success with the NIST model,
one draw for the SIGNAL field (24 bits at BPSK 1/2) and one for the rest at the data rate (none where
both success rates are exactly 1 in floating point: the outcome is certain).

Frames are decided when they go on air, a little before they reach distant receivers. So a frame decided
later may still arrive first at some receiver (it then takes the lock over), and a receiver may start
transmitting before a frame it was to lock on arrives (it then hears nothing of it). Both only concern
arrivals still to come, and the medium keeps propagation delays shorter than the shortest frame, so a
receiver has at most one lock still to come besides the one it may be in.
"""

from __future__ import annotations

import numpy as np

from radios.ieee80211p import constants as k
from radios.ieee80211p import error_model
from radios.ieee80211p.draws import DrawAhead
from radios.ieee80211p.frames import Reason
from radios.ieee80211p.phy import psdu_bits
from radios.ieee80211p.signals import LOCKED, SignalTable

_BUSY, _TX, _BELOW, _REMOVED = (np.int8(r) for r in (Reason.RECEIVER_BUSY, Reason.TRANSMITTING,
                                                      Reason.BELOW_SENSITIVITY, Reason.NODE_REMOVED))
_LOCKED = np.int8(LOCKED)
_LOCKED_OR_BUSY = np.array([LOCKED, Reason.RECEIVER_BUSY], np.int8)  # indexed by "already locked"
_SINR_OR_DECODED = np.array([Reason.SINR, Reason.DECODED], np.int8)  # indexed by "decoded"


class Decider:
    """Per-receiver lock state and the decode draw."""

    def __init__(self, table: SignalTable, rate_mbps: float, sensitivity_mw: float, noise_mw: float,
                 rng: DrawAhead) -> None:
        self.table = table
        self.rate_mbps = rate_mbps
        self.sensitivity_mw = sensitivity_mw
        self.noise_mw = noise_mw
        self.rng = rng
        self._payload_models: dict[int, tuple[int, float]] = {}
        n = table.n_stations
        self.lock_start_ns = np.full(n, -1, np.int64)  # the latest lock (possibly still to come)
        self.lock_end_ns = np.full(n, -1, np.int64)
        self.previous_lock_end_ns = np.full(n, -1, np.int64)  # the lock before the latest
        self.tx_end_ns = np.full(n, -1, np.int64)  # the node's latest transmission

    def arrive(self, row: int, rx: np.ndarray, arrival_ns: np.ndarray, airtime_ns: int,
               power_mw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Decide a frame's status at each receiver as it goes on air, and lock the idle ones.
        Returns (indices into rx of the new locks, receivers whose lock still to come on another frame
        this one took over)."""
        lock_start, lock_end = self.lock_start_ns[rx], self.lock_end_ns[rx]
        locked = (lock_start <= arrival_ns) & (arrival_ns < lock_end)
        locked |= arrival_ns < self.previous_lock_end_ns[rx]
        status = _LOCKED_OR_BUSY.take(locked.view(np.uint8))
        status[arrival_ns < self.tx_end_ns[rx]] = _TX  # transmissions known now started at or before now
        status[power_mw < self.sensitivity_mw] = _BELOW
        self.table.status[row, rx] = status
        new = (status == _LOCKED).nonzero()[0]
        r, arrival = rx[new], arrival_ns[new]
        overtaken = lock_start[new] > arrival
        if np.count_nonzero(overtaken):
            taken_over = r[overtaken]
            self._take_over(taken_over, lock_start[new][overtaken])
            kept = ~overtaken
            self.previous_lock_end_ns[r[kept]] = lock_end[new][kept]
        else:
            taken_over = r[overtaken]
            self.previous_lock_end_ns[r] = lock_end[new]
        self.lock_start_ns[r] = arrival
        self.lock_end_ns[r] = arrival + airtime_ns
        return new, taken_over

    def transmit(self, station: int, start_ns: int, airtime_ns: int) -> bool:
        """The node goes on air: frames it was about to hear arrive while it transmits. Returns whether
        this withdrew a lock still to come (only then can frames be pending at the node)."""
        self.tx_end_ns[station] = start_ns + airtime_ns
        if self.lock_start_ns[station] < start_ns:
            return False
        t = self.table
        rows = t.rows()
        status = t.status[rows, station]
        pending = ((status == _LOCKED) | (status == _BUSY)) & (t.arrival_ns[rows, station] >= start_ns)
        t.status[rows[pending], station] = _TX
        self.lock_start_ns[station] = self.lock_end_ns[station] = -1
        return True

    def abandon(self, station: int, now_ns: int) -> None:
        """The node leaves: its ongoing and future receptions end with NODE_REMOVED."""
        t = self.table
        rows = t.rows()
        status = t.status[rows, station]
        gone = (status == _LOCKED) | ((t.arrival_ns[rows, station] > now_ns) & (status > 0) & (status < _LOCKED))
        t.status[rows[gone], station] = _REMOVED
        self.reset(station)

    _PER_NODE = ("lock_start_ns", "lock_end_ns", "previous_lock_end_ns", "tx_end_ns")

    def reset(self, station: int) -> None:
        """No lock, no transmission: a node that joins."""
        for name in self._PER_NODE:
            getattr(self, name)[station] = -1

    def _take_over(self, stations: np.ndarray, pending_start_ns: np.ndarray) -> None:
        """The locks still to come at these nodes (arriving at pending_start_ns) lose to an earlier frame."""
        t = self.table
        rows = t.rows()
        ix = np.ix_(rows, stations)
        r, c = ((t.status[ix] == _LOCKED) & (t.arrival_ns[ix] == pending_start_ns)).nonzero()
        t.status[rows[r], stations[c]] = _BUSY

    def decode(self, row: int, rx: np.ndarray, arrival_ns: np.ndarray, power_mw: np.ndarray,
               payload_bytes: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """At the frame's end: the minimum SINR at its locked receivers and the NIST draws. Returns
        (statuses over rx, indices into rx of the locked receivers, their linear SINR, which of those
        decoded it)."""
        t = self.table
        status = t.status[row, rx]
        locked = (status == _LOCKED).nonzero()[0]
        if locked.size == 0:
            return status, locked, np.empty(0), np.empty(0, bool)
        interference = self._max_interference_mw(row, rx, locked, arrival_ns)
        sinr = power_mw.take(locked) / (self.noise_mw + interference)
        n_bits, certain = self._payload_model(payload_bytes)
        ok = sinr >= certain  # there both draws would succeed whatever they are: none is needed
        unsure = (sinr < certain).nonzero()[0]
        if unsure.size:
            draws = self.rng.standard_gumbel(2 * unsure.size)  # per receiver: SIGNAL field, then the rest
            ok[unsure] = error_model.frame_draws_pass(self.rate_mbps, sinr.take(unsure), n_bits,
                                                      draws[:unsure.size], draws[unsure.size:])
        status[locked] = _SINR_OR_DECODED.take(ok.view(np.uint8))
        t.status[row, rx] = status
        return status, locked, sinr, ok

    def _payload_model(self, payload_bytes: int) -> tuple[int, float]:
        """Bits after the SIGNAL field, and the linear SINR from which both draws always succeed."""
        model = self._payload_models.get(payload_bytes)
        if model is None:
            n_bits = psdu_bits(payload_bytes)
            certain_db = max(error_model.certain_db(k.SIGNAL_RATE_MBPS, k.SIGNAL_BITS),
                             error_model.certain_db(self.rate_mbps, n_bits))
            # (a hair above it in linear terms, so that rounding the conversion cannot skip a draw)
            model = self._payload_models[payload_bytes] = n_bits, 10.0 ** (certain_db / 10.0) * (1 + 1e-12)
        return model

    def _max_interference_mw(self, row: int, rx: np.ndarray, locked: np.ndarray,
                             arrival_ns: np.ndarray) -> np.ndarray | float:
        """Maximum at each locked receiver, over the frame after its preamble, of the summed power of the
        other signals; it is reached at the window's start or at some other signal's arrival inside it."""
        t = self.table
        tx = t.tx[row]
        assert tx is not None
        others = tx.overlapping
        if not others:
            return 0.0
        r, arrival_ns = rx.take(locked), arrival_ns.take(locked)
        start_ns, end_ns = arrival_ns + k.PREAMBLE_NS, arrival_ns + tx.airtime_ns
        if len(others) == 1:  # one interferer: its power wherever it meets the window
            other = others[0]
            arrival = t.arrival_ns[other][r]
            meets = (arrival < end_ns) & (arrival + t.airtime_ns[other] > start_ns)
            return np.where(meets, t.power_mw[other][r], 0.0)
        ix = np.ix_(others, r)
        arrival, power = t.arrival_ns[ix], t.power_mw[ix]
        end = arrival + t.airtime_ns[others, None]
        instants = np.vstack((start_ns[None, :], arrival))  # (1 + others, receivers)
        inside = (instants >= start_ns) & (instants < end_ns)
        on = (arrival[None] <= instants[:, None]) & (instants[:, None] < end[None])
        return np.where(inside, (power[None] * on).sum(axis=1), 0.0).max(axis=0)

    def grow(self, n_stations: int) -> None:
        for name in self._PER_NODE:
            old = getattr(self, name)
            setattr(self, name, np.pad(old, (0, n_stations - old.size), constant_values=-1))
