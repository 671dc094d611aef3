"""The shared 802.11p channel in a SimPy environment: radios join and leave, the kernel pushes positions,
frames are broadcast with EDCA and received through the PHY model.

Time is integer nanoseconds (`env.now`). Channel access, carrier sense and locks run in a sequential core
(`core`) advanced lazily to `env.now` whenever the medium is used (a send, a node joining or leaving,
positions, records, metrics); SimPy sees at most one wake-up pending: the next time a callback is due, or
while frames are queued the latest event known. Ended frames are decided, recorded and delivered in batches.

Delivery. When a frame has ended at every in-range receiver (at `max(rx_end_ns)` over them), the
medium calls (at that instant when these callbacks are set; `take_deliveries()` instead hands the same
over at the next call), in this order, `medium.on_delivery(frame, receiver_ids, rx_power_dbm, rx_end_ns)` once
with every receiver that decoded it, then `radio.on_receive(frame, rx_power_dbm, time_ns)` of each of
those receivers that set one (time_ns is that receiver's own end of reception). So no receiver learns of
a frame before its exact end of reception; a receiver may learn of it up to the spread of propagation
delays (at most a few microseconds within a few kilometres) after it.

Nodes. Each radio is a station: a dense index (reused once its node has left and every frame that may hold
it is decided) into the core's per-node arrays. A node that joins hears, and senses, only the frames
that go on air after it joined; a frame's received powers and delays are fixed by the positions when it
goes on air. Records (`medium.records`) hold every transmission, every (frame, in-range receiver) outcome
and every dropped frame; `channel_busy_ratio()` gives each node's sensed busy time.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Hashable

import numpy as np
import simpy

from radios.ieee80211p import core
from radios.ieee80211p.config import Ieee80211pConfig
from radios.ieee80211p.constants import MAX_PAYLOAD_BYTES
from radios.ieee80211p.decider import Decider
from radios.ieee80211p.finished import Finished, take_finished
from radios.ieee80211p.frames import AccessCategory, Frame, Reason
from radios.ieee80211p.geometry import near_table
from radios.ieee80211p.phy import airtime_ns, noise_floor_dbm
from radios.ieee80211p.queues import queued_ids, replace_or_refuse, same_key_slot
from radios.ieee80211p.radio import Radio
from radios.ieee80211p.records import Records
from radios.ieee80211p.runner import CoreRunner, generators
from radios.ieee80211p.spatial import SpatialGrid
from radios.units import NS_PER_S, SPEED_OF_LIGHT_M_S, dbm_to_mw

Delivery = tuple[Frame, np.ndarray, np.ndarray, np.ndarray]  # frame, receiver ids, rx_power_dbm, rx_end_ns
DeliveryHook = Callable[[Frame, np.ndarray, np.ndarray, np.ndarray], None]

INTERFERENCE_MARGIN_DB = 10.0  # signals weaker than noise - 10 dB are ignored
SETTLE_EVERY = 512  # transmissions: frames that ended are decided, recorded and delivered in batches


class Medium:
    """One 802.11p channel shared by every radio added to it."""

    def __init__(self, env: simpy.Environment, rng: np.random.SeedSequence | np.random.Generator,
                 config: Ieee80211pConfig | None = None, initial_nodes: int = 64) -> None:
        self.env = env
        self.config = config = config or Ieee80211pConfig()
        fading_rng, decoding_rng, backoff_rng = generators(rng, 3)
        phy = config.phy
        eirp_dbm = phy.tx_power_dbm + 2.0 * phy.antenna_gain_dbi
        self._tx_mw = float(dbm_to_mw(eirp_dbm))
        self._rate_mbps = phy.rate_mbps
        noise_dbm = noise_floor_dbm(phy.noise_figure_db)
        self._chain = config.channel.chain()
        # Beyond this a frame could reach a receiver after a later frame's start there had to be decided.
        limit_m = SPEED_OF_LIGHT_M_S * (airtime_ns(0, phy.rate_mbps) - 1) / NS_PER_S
        self.range_m = self._chain.range_m(eirp_dbm, noise_dbm - INTERFERENCE_MARGIN_DB, limit_m)
        n = initial_nodes
        self.core = CoreRunner(n, config.mac.queue_length, self._tx_mw, float(dbm_to_mw(phy.sensitivity_dbm)),
                               float(dbm_to_mw(phy.cca_threshold_dbm)), self._chain, fading_rng, backoff_rng)
        self.decider = Decider(phy.rate_mbps, float(dbm_to_mw(noise_dbm)), decoding_rng)
        self._records = Records(config.record_receptions)
        self.on_delivery: DeliveryHook | None = None
        self._grid = SpatialGrid(self.range_m)
        self._grid_dirty = False
        self._station_of: dict[int, int] = {}
        self._radio_at: list[Radio | None] = [None] * n
        self._node_at = np.full(n, -1, np.int64)
        self._joined_ns = np.zeros(n, np.int64)
        self._xy = np.full((n, 2), np.nan)
        self._alive = np.zeros(n, bool)
        self._has_callback = np.zeros(n, bool)
        self._listeners = 0  # radios with an on_receive callback
        self._free_stations = list(range(n - 1, -1, -1))
        self._retiring: list[tuple[int, int]] = []  # (station, first transmission it cannot appear in)
        self._past_nodes: list[tuple[int, int, int, int]] = []  # (node, joined, removed, busy), removed nodes
        self._frames: dict[int, Frame] = {}  # queued or on air, by frame id
        self._recorded_tx = 0  # transmissions recorded so far
        self._deliveries: list[Delivery] | None = None  # kept for take_deliveries once it is called
        self._wake_ns: int | None = None
        self._next_frame_id = 0

    @property
    def records(self) -> Records:
        """Every transmission, (frame, in-range receiver) outcome and drop up to now."""
        self.advance()
        return self._records

    def advance(self) -> None:
        """Run the channel up to now, and record, decide and deliver what ended meanwhile."""
        self._run(settle=True)

    def _run(self, settle: bool, send: tuple[int, int, int, int] = (-1, 0, 0, 0)) -> None:
        """Run the core up to now (queueing a frame first: station, access category, frame id, airtime);
        settle the frames that ended when asked to, when callbacks are due at their exact time, or once enough
        have piled up (they are settled in batches)."""
        now = self.env.now
        if self._grid_dirty and (send[0] >= 0 or self.core.meta[0]["heap_size"] > 0):  # (else none can send)
            self._rebuild_grid()
        wake = self.core.run(now, self._exact_callbacks(), *send)
        m = self.core.meta[0]
        settle = settle or self._exact_callbacks() or m["next_tx"] - m["oldest_tx"] >= SETTLE_EVERY
        if settle:
            self._record_transmissions()
            if m["oldest_tx"] < m["next_tx"]:
                self._receive(take_finished(self.core, self.decider, self._frames, now))
        self._schedule_wake(wake)

    def _exact_callbacks(self) -> bool:
        return self.on_delivery is not None or self._listeners > 0

    def take_deliveries(self) -> list[Delivery]:
        """The frames decoded somewhere since the last call, in the order they ended (from the first call on:
        a caller that polls instead of being called back)."""
        if self._deliveries is None:
            self._deliveries = []
        self.advance()
        taken, self._deliveries = self._deliveries, []
        return taken

    # --- nodes -------------------------------------------------------------------------------------

    def add_radio(self, node_id: int, xy_m: tuple[float, float] | None = None) -> Radio:
        """A radio for a new node (optionally at a position; otherwise set it with set_positions)."""
        if node_id in self._station_of:
            raise ValueError(f"node {node_id} already has a radio on this medium")
        self.advance()
        station = self._take_station()
        radio = Radio(self, node_id, station)
        self._station_of[node_id] = station
        self._radio_at[station] = radio
        self._node_at[station] = node_id
        self._joined_ns[station] = self.env.now
        self._alive[station] = True
        self._xy[station] = np.nan if xy_m is None else _finite(xy_m)
        self._grid_dirty = True
        core.join(self.core.st, self.core.counters, station)
        return radio

    def remove_radio(self, node_id: int) -> None:
        """The node leaves: its queued frames are dropped, its frame on air (if any) completes, and the
        receptions not decided yet at it end with NODE_REMOVED (those in progress or still to come, and
        those that ended less than the delay spread ago: a frame is decided at its farthest receiver)."""
        if node_id not in self._station_of:
            raise ValueError(f"node {node_id} has no radio on this medium")
        self.advance()
        station = self._station_of.pop(node_id)
        now = self.env.now
        for frame_id in queued_ids(self.core, station):
            self._records.drop(self._frames.pop(frame_id), Reason.NODE_REMOVED, now)
        self._past_nodes.append((node_id, int(self._joined_ns[station]), now, self._busy_ns(station, now)))
        c = self.core
        core.leave(c.st, c.counters, c.txs, c.rx, c.meta, station, now)
        radio = self._radio_at[station]
        assert radio is not None
        radio.removed = True
        self._radio_at[station] = None
        self._alive[station] = False
        self._listen(station, False)
        self._grid_dirty = True
        self._retiring.append((station, int(c.meta[0]["next_tx"])))

    def set_positions(self, node_ids: np.ndarray, xy_m: np.ndarray) -> None:
        """Positions (metres, shape (n, 2)) of these nodes, constant until the next update."""
        try:
            stations = np.fromiter((self._station_of[int(i)] for i in node_ids), np.int64, len(node_ids))
        except KeyError as exc:
            raise ValueError(f"node {exc.args[0]} has no radio on this medium") from None
        xy = _finite(xy_m)
        self.advance()  # frames up to now went on air with the positions before
        self._xy[stations] = xy
        self._grid_dirty = True

    def _listen(self, station: int, on: bool) -> None:
        self._listeners += int(on) - int(self._has_callback[station])
        self._has_callback[station] = on

    def radio(self, node_id: int) -> Radio:
        radio = self._radio_at[self._station_of[node_id]]
        assert radio is not None
        return radio

    def channel_busy_ratio(self) -> dict[str, np.ndarray]:
        """Per node (present and past): time observed, time the medium was sensed busy, their ratio."""
        self.advance()
        now = self.env.now
        rows = self._past_nodes + [(node, int(self._joined_ns[station]), now, self._busy_ns(station, now))
                                   for node, station in self._station_of.items()]
        node, joined, until, busy = np.array(rows, np.int64).reshape(-1, 4).T
        observed = until - joined
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = np.where(observed > 0, busy / observed, np.nan)
        return {"node_id": node, "observed_ns": observed, "busy_ns": busy, "busy_ratio": ratio}

    def _busy_ns(self, station: int, now_ns: int) -> int:
        s = self.core.st[station]
        return int(s["past_busy_ns"]) + (now_ns - int(s["busy_since_ns"]) if s["busy"] else 0)

    def queued_frames(self) -> int:
        """Frames still waiting in a MAC queue (neither on air nor dropped): "pending" at the end of a run."""
        self.advance()
        return int(self.core.counters["queued"][self._alive].sum())

    # --- sending -----------------------------------------------------------------------------------

    def _send(self, radio: Radio, payload: bytes, ac: AccessCategory, replace_key: Hashable | None) -> Frame:
        if radio.removed:
            raise RuntimeError(f"node {radio.node_id} was removed from the medium")
        if len(payload) > MAX_PAYLOAD_BYTES:
            raise ValueError(f"payload of {len(payload)} bytes exceeds the {MAX_PAYLOAD_BYTES}-byte maximum")
        if math.isnan(self._xy[radio._station, 0]):
            raise RuntimeError(f"node {radio.node_id} sends but its position was never set")
        now = self.env.now
        frame = Frame(self._next_frame_id, radio.node_id, payload, ac, now, replace_key)
        self._next_frame_id += 1
        station = radio._station
        if self.core.counters[station, ac]["queued"] >= self.config.mac.queue_length or \
                same_key_slot(self.core, self._frames, station, frame) is not None:
            self._run(settle=False)  # frames may have left that queue for the air since the core last ran
        airtime = airtime_ns(len(payload), self._rate_mbps)
        dropped = replace_or_refuse(self.core, self._frames, station, frame, airtime)
        if dropped is not None:
            self._records.drop(dropped[0], dropped[1], now)
        else:
            self._frames[frame.frame_id] = frame
            self._run(False, (station, int(ac), frame.frame_id, airtime))
        return frame

    def _schedule_wake(self, wake: int) -> None:
        """Keep one wake-up pending: at the next frame end or counter due with callbacks to call at their
        exact time; else at the latest event known (the run goes on until the channel's work is done)."""
        if wake < self.env.now or (self._wake_ns is not None and self._wake_ns <= wake):
            return
        self._wake_ns = wake
        self.env.timeout(wake - self.env.now).callbacks.append(self._on_wake)

    def _on_wake(self, _event: simpy.Event) -> None:
        if self._wake_ns != self.env.now:
            return  # an earlier wake-up took its place
        self._wake_ns = None
        if self._exact_callbacks() or self.core.meta[0]["queued"] > 0:
            self._run(settle=False)
        elif self.core.latest_ns() > self.env.now:  # nothing queued: no frame can go on air before the next
            self._schedule_wake(self.core.latest_ns())  # send; the work known may wait for the next look

    # --- receiving ---------------------------------------------------------------------------------

    def _record_transmissions(self) -> None:
        """The frames that went on air since the last look, in the order they did."""
        txs, next_tx = self.core.txs, int(self.core.meta[0]["next_tx"])
        new = txs[np.arange(self._recorded_tx, next_tx) % txs.size]
        for frame_id, start_ns, airtime in zip(*(new[c].tolist() for c in ("frame_id", "start_ns", "airtime_ns")),
                                               strict=True):
            frame = self._frames[frame_id]
            frame.tx_start_ns = start_ns
            self._records.transmission(frame, airtime)
        self._recorded_tx = next_tx

    def _receive(self, done: Finished) -> None:
        """Record the receptions of frames that ended and hand over the decoded ones."""
        tx, sizes, rx = done.tx, done.sizes, done.rx
        if tx.size == 0:
            return
        receivers = self._node_at[rx["station"]]
        frame_ids = tx["frame_id"]
        self._records.receptions_batch(frame_ids, tx["start_ns"], tx["airtime_ns"], sizes, receivers,
                                       rx["distance_m"], rx["power_mw"], rx["delay_ns"], done.status, done.sinr)
        frames = [self._frames.pop(f) for f in frame_ids.tolist()]
        if self.on_delivery is None and not self._listeners and self._deliveries is None:
            return
        decoded = done.status == Reason.DECODED
        ends = np.cumsum(sizes)
        rx_end_ns = np.repeat(tx["start_ns"] + tx["airtime_ns"], sizes) + rx["delay_ns"]
        power_dbm = 10.0 * np.log10(rx["power_mw"])
        for frame, start, end in zip(frames, (ends - sizes).tolist(), ends.tolist(), strict=True):
            got = decoded[start:end].nonzero()[0] + start
            if got.size:
                self._deliver(frame, rx["station"][got], receivers[got], power_dbm[got], rx_end_ns[got])

    def _deliver(self, frame: Frame, stations: np.ndarray, ids: np.ndarray, power_dbm: np.ndarray,
                 rx_end_ns: np.ndarray) -> None:
        if self._deliveries is not None:
            self._deliveries.append((frame, ids, power_dbm, rx_end_ns))
        if self.on_delivery is not None:
            self.on_delivery(frame, ids, power_dbm, rx_end_ns)
        if not self._listeners:
            return
        for i in self._has_callback[stations].nonzero()[0].tolist():
            radio = self._radio_at[stations[i]]
            assert radio is not None and radio.on_receive is not None
            radio.on_receive(frame, float(power_dbm[i]), int(rx_end_ns[i]))

    def _rebuild_grid(self) -> None:
        """The geometry towards the nodes within range of each node, for the core."""
        stations = np.flatnonzero(self._alive & ~np.isnan(self._xy[:, 0]))
        if stations.size:  # (with none, no frame can go on air)
            self._grid.rebuild(stations, self._xy[stations])
            self.core.near, self.core.near_count = near_table(self._grid, stations, self._tx_mw, self._chain)
        self.core.row_of[:] = -1
        self.core.row_of[stations] = np.arange(stations.size)
        self._grid_dirty = False

    def _take_station(self) -> int:
        oldest = int(self.core.meta[0]["oldest_tx"])  # every transmission before it is decided and taken
        reusable = [s for s, serial in self._retiring if serial <= oldest]
        if reusable:
            self._retiring = [(s, serial) for s, serial in self._retiring if serial > oldest]
            self._node_at[reusable] = -1
            self._free_stations.extend(reusable)
        if not self._free_stations:
            self._grow(2 * self._node_at.size)
        return self._free_stations.pop()

    def _grow(self, n: int) -> None:
        old = self._node_at.size
        self.core.grow(n)
        self._radio_at.extend([None] * (n - old))
        self._node_at = np.pad(self._node_at, (0, n - old), constant_values=-1)
        self._joined_ns = np.pad(self._joined_ns, (0, n - old))
        self._xy = np.pad(self._xy, ((0, n - old), (0, 0)), constant_values=np.nan)
        self._alive = np.pad(self._alive, (0, n - old))
        self._has_callback = np.pad(self._has_callback, (0, n - old))
        self._free_stations.extend(range(n - 1, old - 1, -1))

    @property
    def n_stations(self) -> int:
        """Stations allocated (nodes present, and those whose old signals may still be decided)."""
        return self._node_at.size


def _finite(xy_m: object) -> np.ndarray:
    xy = np.asarray(xy_m, float)
    if not np.isfinite(xy).all():
        raise ValueError(f"positions must be finite metres, got {xy_m!r}")
    return xy
