"""The shared 802.11p channel in a SimPy environment: radios join and leave, the kernel pushes positions,
frames are broadcast with EDCA and received through the PHY model.

Time is integer nanoseconds (`env.now`). Per frame there are two events: it goes on air (the MAC timer,
shared by all nodes) and its end at the farthest in-range receiver. Everything at the receivers is
computed with array operations over the nodes within the interference range.

Delivery. When a frame has ended at every in-range receiver (at `max(rx_end_ns)` over them), the
medium calls, in this order, `medium.on_delivery(frame, receiver_ids, rx_power_dbm, rx_end_ns)` once
with every receiver that decoded it, then `radio.on_receive(frame, rx_power_dbm, time_ns)` of each of
those receivers that set one (time_ns is that receiver's own end of reception). So no receiver learns of
a frame before its exact end of reception; a receiver may learn of it up to the spread of propagation
delays (at most a few microseconds within a few kilometres) after it.

Nodes. Each radio is a station: a dense index (reused once its node has left and no signal row can hold
it) into the per-node arrays of the PHY and the MAC. A node that joins hears, and senses, only the frames
that go on air after it joined; a frame's received powers and delays are fixed by the positions when it
goes on air. Records (`medium.records`) hold every transmission, every (frame, in-range receiver) outcome
and every dropped frame; `channel_busy_ratio()` gives each node's sensed busy time.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Hashable

import numpy as np
import simpy

from radios.ieee80211p.config import Ieee80211pConfig
from radios.ieee80211p.constants import MAX_PAYLOAD_BYTES
from radios.ieee80211p.draws import DrawAhead
from radios.ieee80211p.frames import AccessCategory, Frame, Reason
from radios.ieee80211p.mac import FOREVER_NS, Edca
from radios.ieee80211p.phy import airtime_ns, noise_floor_dbm
from radios.ieee80211p.receivers import Receivers
from radios.ieee80211p.records import Records
from radios.ieee80211p.spatial import SpatialGrid
from radios.units import NS_PER_S, SPEED_OF_LIGHT_M_S, dbm_to_mw

Geometry = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]
DeliveryHook = Callable[[Frame, np.ndarray, np.ndarray, np.ndarray], None]
ReceiveCallback = Callable[[Frame, float, int], None]

INTERFERENCE_MARGIN_DB = 10.0  # signals weaker than noise - 10 dB are ignored
_NS_PER_M = NS_PER_S / SPEED_OF_LIGHT_M_S


class Radio:
    """A node's 802.11p interface: `send(payload, ac)`; set `on_receive` to hear decoded frames."""

    __slots__ = ("_medium", "_on_receive", "_station", "node_id", "removed")

    def __init__(self, medium: Medium, node_id: int, station: int) -> None:
        self._medium = medium
        self._station = station
        self._on_receive: ReceiveCallback | None = None
        self.node_id = node_id
        self.removed = False

    @property
    def on_receive(self) -> ReceiveCallback | None:
        """fn(frame, rx_power_dbm, time_ns), called for each frame this node decodes."""
        return self._on_receive

    @on_receive.setter
    def on_receive(self, fn: ReceiveCallback | None) -> None:
        self._on_receive = fn
        self._medium._listen(self._station, fn is not None)

    def send(self, payload: bytes, ac: AccessCategory = AccessCategory.BE,
             replace_key: Hashable | None = None) -> Frame:
        """Queue a broadcast of these payload bytes; a queued frame with the same replace_key is replaced."""
        return self._medium._send(self, payload, ac if type(ac) is AccessCategory else AccessCategory(ac),
                                  replace_key)


class Medium:
    """One 802.11p channel shared by every radio added to it."""

    def __init__(self, env: simpy.Environment, rng: np.random.SeedSequence | np.random.Generator,
                 config: Ieee80211pConfig | None = None, initial_nodes: int = 64) -> None:
        self.env = env
        self.config = config = config or Ieee80211pConfig()
        # the propagation models draw from a plain Generator (any of its methods); the decider's Gumbel
        # draws and the MAC's backoffs come in blocks from theirs (radios.ieee80211p.draws)
        fading_rng, decoding_rng, backoff_rng = _generators(rng, 3)
        phy = config.phy
        self._rate_mbps = phy.rate_mbps
        eirp_dbm = phy.tx_power_dbm + 2.0 * phy.antenna_gain_dbi
        self._tx_mw = float(dbm_to_mw(eirp_dbm))
        noise_dbm = noise_floor_dbm(phy.noise_figure_db)
        self._chain = config.channel.chain()
        self._fading_rng = fading_rng
        # Beyond this the batched reception logic would see arrivals later than the shortest frame lasts.
        limit_m = SPEED_OF_LIGHT_M_S * (airtime_ns(0, phy.rate_mbps) - 1) / NS_PER_S
        self.range_m = self._chain.range_m(eirp_dbm, noise_dbm - INTERFERENCE_MARGIN_DB, limit_m)
        n = initial_nodes
        self.phy = Receivers(n, phy.rate_mbps, float(dbm_to_mw(phy.sensitivity_dbm)), float(dbm_to_mw(noise_dbm)),
                             float(dbm_to_mw(phy.cca_threshold_dbm)), DrawAhead(decoding_rng))
        self.mac = Edca(config.mac, n, DrawAhead(backoff_rng), self.phy.sensing)
        self.records = Records(config.record_receptions)
        self.on_delivery: DeliveryHook | None = None
        self._grid = SpatialGrid(self.range_m)
        self._grid_dirty = False
        # per grid row, the geometry towards the nodes within range, in scan order (see _rebuild_grid)
        self._near: tuple[np.ndarray, ...] = ()
        self._near_count: list[int] = []
        self._max_delay_ns: list[int] = []
        self._station_of: dict[int, int] = {}
        self._radio_at: list[Radio | None] = [None] * n
        self._node_at = np.full(n, -1, np.int64)
        self._joined_ns = np.zeros(n, np.int64)
        self._xy = np.full((n, 2), np.nan)
        self._alive = np.zeros(n, bool)
        self._has_callback = np.zeros(n, bool)
        self._listeners = 0  # radios with an on_receive callback
        self._free_stations = list(range(n - 1, -1, -1))
        self._retiring: list[tuple[int, int]] = []  # (station, first row serial it cannot appear in)
        self._past_nodes: list[tuple[int, int, int, int]] = []  # (node, joined, removed, busy), removed nodes
        self._timers: list[int] = []  # pending MAC timer times, latest first
        self._next_frame_id = 0

    # --- nodes -------------------------------------------------------------------------------------

    def add_radio(self, node_id: int, xy_m: tuple[float, float] | None = None) -> Radio:
        """A radio for a new node (optionally at a position; otherwise set it with set_positions)."""
        if node_id in self._station_of:
            raise ValueError(f"node {node_id} already has a radio on this medium")
        station = self._take_station()
        radio = Radio(self, node_id, station)
        self._station_of[node_id] = station
        self._radio_at[station] = radio
        self._node_at[station] = node_id
        self._joined_ns[station] = self.env.now
        self._alive[station] = True
        self._xy[station] = np.nan if xy_m is None else _finite(xy_m)
        self._grid_dirty = True
        self.mac.reset(station)
        self.phy.join(station)
        return radio

    def remove_radio(self, node_id: int) -> None:
        """The node leaves: its queued frames are dropped, its frame on air (if any) completes, and the
        receptions not decided yet at it end with NODE_REMOVED (those in progress or still to come, and
        those that ended less than the delay spread ago: a frame is decided at its farthest receiver)."""
        if node_id not in self._station_of:
            raise ValueError(f"node {node_id} has no radio on this medium")
        station = self._station_of.pop(node_id)
        now = self.env.now
        for frame in self.mac.reset(station):
            self.records.drop(frame, Reason.NODE_REMOVED, now)
        self._past_nodes.append((node_id, int(self._joined_ns[station]), now, self.phy.leave(station, now)))
        radio = self._radio_at[station]
        assert radio is not None
        radio.removed = True
        self._radio_at[station] = None
        self._alive[station] = False
        self._listen(station, False)
        self._grid_dirty = True
        self._retiring.append((station, self.phy.next_serial()))

    def set_positions(self, node_ids: np.ndarray, xy_m: np.ndarray) -> None:
        """Positions (metres, shape (n, 2)) of these nodes, constant until the next update."""
        try:
            stations = np.fromiter((self._station_of[int(i)] for i in node_ids), np.int64, len(node_ids))
        except KeyError as exc:
            raise ValueError(f"node {exc.args[0]} has no radio on this medium") from None
        self._xy[stations] = _finite(xy_m)
        self._grid_dirty = True

    def _listen(self, station: int, on: bool) -> None:
        self._listeners += int(on) - int(self._has_callback[station])
        self._has_callback[station] = on

    def radio(self, node_id: int) -> Radio:
        radio = self._radio_at[self._station_of[node_id]]
        assert radio is not None
        return radio

    # --- metrics -----------------------------------------------------------------------------------

    def channel_busy_ratio(self) -> dict[str, np.ndarray]:
        """Per node (present and past): time observed, time the medium was sensed busy, their ratio."""
        now = self.env.now
        rows = self._past_nodes + [(node, int(self._joined_ns[station]), now, self.phy.busy_ns(station, now))
                                   for node, station in self._station_of.items()]
        node, joined, until, busy = np.array(rows, np.int64).reshape(-1, 4).T
        observed = until - joined
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = np.where(observed > 0, busy / observed, np.nan)
        return {"node_id": node, "observed_ns": observed, "busy_ns": busy, "busy_ratio": ratio}

    def queued_frames(self) -> int:
        """Frames still waiting in a MAC queue (neither on air nor dropped): "pending" at the end of a run."""
        return self.mac.queued()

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
        dropped = self.mac.enqueue(station, frame, now)
        if dropped is not None:
            self.records.drop(dropped[0], dropped[1], now)
        elif self.mac.due_now(station, ac, now):  # an idle medium: on air at once (no timer event needed)
            self._transmit(station, self.mac.begin_transmission(station, now))
        self._schedule_timer()
        return frame

    def _schedule_timer(self) -> None:
        due = self.mac.next_due_ns()
        if due < FOREVER_NS and (not self._timers or due < self._timers[-1]):
            self._timers.append(due)
            self.env.timeout(due - self.env.now).callbacks.append(self._on_timer)

    def _on_timer(self, _event: simpy.Event) -> None:
        now = self.env.now
        self._timers.pop()
        for station in self.mac.due_stations(now):
            self._transmit(station, self.mac.begin_transmission(station, now))
        self._schedule_timer()

    def _transmit(self, station: int, frame: Frame) -> None:
        now = self.env.now
        airtime = airtime_ns(len(frame.payload), self._rate_mbps)
        frame.tx_start_ns = now
        rx, ids, distance, delay, median_mw, max_delay = self._geometry(station)
        power = self._chain.apply_random(median_mw, distance, self._fading_rng, self._tx_mw)
        last_end = now + max_delay + airtime
        on_air = self.phy.transmit(frame, station, now, airtime, rx, ids, distance, delay, power, last_end)
        self.records.transmission(frame, airtime)
        self.mac.on_busy(on_air.busy, now)
        if on_air.withdrawn.size:
            self.phy.recompute(on_air.withdrawn, now)
            self.mac.refresh(on_air.withdrawn, now)
        end = self.env.timeout(last_end - now)
        end.callbacks.append(lambda _event, row=on_air.row: self._end_of_frame(row))

    def _geometry(self, station: int) -> Geometry:
        """The nodes within range of a sender (stations and node ids), their distance, propagation delay (ns) and
        median received power (mW), and the longest delay; views into the all-pairs arrays."""
        if self._grid_dirty:
            self._rebuild_grid()
        row = self._grid.row(station)
        n = self._near_count[row]
        rx, ids, distance, delay, median_mw = self._near
        return rx[row, :n], ids[row, :n], distance[row, :n], delay[row, :n], median_mw[row, :n], \
            self._max_delay_ns[row]

    def _rebuild_grid(self) -> None:
        """All pairs at once: distances, propagation delays and median received powers (elementwise, so
        exactly the values a per-sender computation gives), each row put in its scan order."""
        stations = np.flatnonzero(self._alive & ~np.isnan(self._xy[:, 0]))
        grid = self._grid
        grid.rebuild(stations, self._xy[stations])
        distance = grid.distance_m
        delay_ns = (distance * _NS_PER_M + 0.5).astype(np.int64)
        median_mw = self._tx_mw * self._chain.median_gain(distance)
        rx, delay_ns = grid.in_scan_order(np.broadcast_to(stations, distance.shape)), grid.in_scan_order(delay_ns)
        self._near = rx, self._node_at[rx], grid.in_scan_order(distance), delay_ns, grid.in_scan_order(median_mw)
        self._near_count = count = grid.counts()
        near = np.arange(stations.size) < np.array(count, np.int64)[:, None]
        self._max_delay_ns = np.where(near, delay_ns, 0).max(axis=1, initial=0).tolist()
        self._grid_dirty = False

    # --- receiving ---------------------------------------------------------------------------------

    def _end_of_frame(self, row: int) -> None:
        tx, status, locked, sinr, ok = self.phy.end_of_frame(row, self.env.now)
        frame, airtime, ids, power = tx.frame, tx.airtime_ns, tx.receiver_ids, tx.power_mw
        self.records.receptions_of(frame, airtime, ids, tx.distance_m, power, tx.delay_ns, status, locked,
                                   sinr)
        if (self.on_delivery is not None or self._listeners) and ok.any():
            decoded = locked[ok]
            self._deliver(frame, tx.receivers[decoded], ids[decoded], power[decoded],
                          tx.arrival_ns[decoded] + airtime)

    def _deliver(self, frame: Frame, stations: np.ndarray, ids: np.ndarray, power_mw: np.ndarray,
                 rx_end_ns: np.ndarray) -> None:
        power_dbm = 10.0 * np.log10(power_mw)
        if self.on_delivery is not None:
            self.on_delivery(frame, ids, power_dbm, rx_end_ns)
        if not self._listeners:
            return
        for i in self._has_callback[stations].nonzero()[0].tolist():
            radio = self._radio_at[stations[i]]
            assert radio is not None and radio.on_receive is not None
            radio.on_receive(frame, float(power_dbm[i]), int(rx_end_ns[i]))

    # --- stations -----------------------------------------------------------------------------------

    def _take_station(self) -> int:
        if self._retiring:
            self.phy.release(self.env.now)
        oldest = self.phy.oldest_serial()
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
        self.phy.grow(n)
        self.mac.grow(n)
        self._radio_at.extend([None] * (n - old))
        self._node_at = np.pad(self._node_at, (0, n - old), constant_values=-1)
        self._joined_ns = np.pad(self._joined_ns, (0, n - old))
        self._xy = np.pad(self._xy, ((0, n - old), (0, 0)), constant_values=np.nan)
        self._alive = np.pad(self._alive, (0, n - old))
        self._has_callback = np.pad(self._has_callback, (0, n - old))
        self._free_stations.extend(range(n - 1, old - 1, -1))


def _finite(xy_m: object) -> np.ndarray:
    xy = np.asarray(xy_m, float)
    if not np.isfinite(xy).all():
        raise ValueError(f"positions must be finite metres, got {xy_m!r}")
    return xy


def _generators(rng: np.random.SeedSequence | np.random.Generator, n: int) -> list[np.random.Generator]:
    """Independent generators, one per purpose, from the seed sequence or generator given."""
    if isinstance(rng, np.random.SeedSequence):
        return [np.random.default_rng(s) for s in rng.spawn(n)]
    return rng.spawn(n)
