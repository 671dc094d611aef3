"""The LTE V2N network: UEs attach to cells and push to / pull from the edge relay server.

Path of a push: `LteInterface.push` -> uplink buffer -> SR at the UE's next SR occasion (per-UE
offset), grant `grant_delay_ttis` later, PUSCH 4 TTIs after the grant (or, with pre-allocated access,
the first TTI at or after the push) -> RB scheduling and HARQ (`link`) -> eNB -> backhaul -> server.
A pull is a small uplink request on the same path; the server answers it with the fresh messages
of the area, and the response goes back over the backhaul and the downlink (first TTI at or after it
reaches the eNB, HARQ, then `dl_decode_ttis` before the application sees it).

With the defaults and no load, the time from push to server is (see `expected_uplink_ms`)
  SR wait (uniform over the 10 ms period: 5 ms) + grant 3 + n+4 4 + transmission 1
  + 8 ms x E[retransmissions | delivered] (0.886 ms at BLER 0.1, 3 retx) + backhaul 2.25 = 16.1 ms,
and (`expected_downlink_ms`) a pull response takes backhaul 2.25 + wait for the TTI 0.5 + 1
+ decode 4 + HARQ 0.886 = 8.6 ms from the server to the vehicle (a response within one transport
block): 24.8 ms vehicle to vehicle.

Timing conventions: an SR (or a pre-allocated PUSCH) can use a subframe that starts at or after the
data arrives; the eNB has an uplink transport block at the end of its TTI. No handover: a packet is
finished by the cell it was queued in; attachment (nearest site in range) follows each
`set_positions`. Every push and pull ends with an `Outcome`; the tables hold their exact times.

Events: one SimPy handler per TTI in which something happens, for every cell and both directions. At
the start of TTI n it hands out the responses decoded then, lets the server take, in time order, the
packets that reached it since the previous TTI (at their exact arrival instants: the server is pure
bookkeeping, so doing it up to a TTI later changes no outcome), then schedules each link's TTI n.
"""

from __future__ import annotations

from collections.abc import Callable
from operator import itemgetter
from typing import NamedTuple

import numpy as np
import simpy

from radios.lte import deliveries
from radios.lte.backhaul import Backhaul, mean_delay_ms
from radios.lte.cells import NO_CELL, Cells
from radios.lte.config import LteConfig
from radios.lte.constants import GRANT_TO_PUSCH_TTIS, HARQ_RTT_TTIS, TTI_NS
from radios.lte.harq import HarqDraws, mean_retx_delivered
from radios.lte.link import LinkEngine, Sdu
from radios.lte.phy import DOWNLINK, UPLINK, CqiByDistance
from radios.lte.scheduler import make_scheduler
from radios.outages import Outages, outage_intervals_ns
from radios.outcomes import Outcome
from radios.records import UNSET, Table
from radios.relay import PullResponse, RelayServer, StoredMessage, Tile

_PUSH, _PULL = 0, 1

# Pushes and pulls share their uplink columns, so the uplink code writes either table alike.
_COMMON = ("node", "cell", "outcome", "end_ns", "enb_ns", "ul_retx")
PUSH_COLUMNS = (*_COMMON, "push_ns", "size_bytes", "server_ns")
PULL_COLUMNS = (*_COMMON, "pull_ns", "served_ns", "dl_enb_ns", "delivered_ns", "dl_retx", "n_messages",
                "response_bytes")
DELIVERY_COLUMNS = deliveries.COLUMNS


class PullDelivery(NamedTuple):
    """A pull response as the vehicle receives it: the carried messages and the pull's times."""

    receiver: int
    pull_id: int
    pull_ns: int
    served_ns: int
    delivered_ns: int
    messages: list[StoredMessage]


class LteInterface:
    """One node's LTE radio. `on_delivery(PullDelivery)` is called when a pull response arrives."""

    __slots__ = ("_net", "bits_per_rb", "cell", "node_id", "on_delivery", "removed_ns", "sr_offset",
                 "x_m", "y_m")

    def __init__(self, net: LteNetwork, node_id: int, sr_offset: int, bits_per_rb: list[int],
                 on_delivery: Callable[[PullDelivery], None] | None) -> None:
        self._net = net
        self.node_id = node_id
        self.sr_offset = sr_offset
        self.bits_per_rb = bits_per_rb
        self.on_delivery = on_delivery
        self.cell = NO_CELL
        self.x_m = 0.0
        self.y_m = 0.0
        self.removed_ns: int | None = None

    def push(self, message: bytes) -> int:
        """Send `message` (the latest awareness message) to the relay server; returns the push id."""
        return self._net._push(self, message)

    def pull(self) -> int:
        """Ask the server for the fresh messages of this node's area; returns the pull id."""
        return self._net._pull(self)


def _generators(seed: np.random.SeedSequence | np.random.Generator, n: int) -> list[np.random.Generator]:
    if isinstance(seed, np.random.SeedSequence):
        return [np.random.default_rng(s) for s in seed.spawn(n)]
    if isinstance(seed, np.random.Generator):
        return seed.spawn(n)
    raise TypeError(f"seed must be a numpy SeedSequence or Generator, not {type(seed).__name__}")


def expected_uplink_ms(config: LteConfig) -> float:
    """Unloaded mean push-to-server latency for data arriving uniformly in time (module docstring)."""
    if config.access == "preallocated":
        access = 0.5
    else:
        access = config.sr_period_ms / 2 + config.grant_delay_ttis + GRANT_TO_PUSCH_TTIS
    harq = HARQ_RTT_TTIS * mean_retx_delivered(config.ul_bler, config.max_retx)
    return access + 1 + harq + _backhaul_ms(config)


def expected_downlink_ms(config: LteConfig) -> float:
    """Unloaded mean server-to-vehicle latency of a response that fits one transport block."""
    harq = HARQ_RTT_TTIS * mean_retx_delivered(config.dl_bler, config.max_retx)
    return _backhaul_ms(config) + 0.5 + 1 + config.dl_decode_ttis + harq


def _backhaul_ms(config: LteConfig) -> float:
    return mean_delay_ms(config.backhaul_delay_ms, config.backhaul_jitter, config.backhaul_jitter_ms)


class LteNetwork:
    """Cells, their uplink/downlink engines, the UEs and the records; talks to one relay server."""

    def __init__(self, env: simpy.Environment, config: LteConfig, server: RelayServer,
                 seed: np.random.SeedSequence | np.random.Generator) -> None:
        sr_rng, ul_rng, dl_rng, bh_rng = _generators(seed, 4)
        self.env = env
        self.config = config
        self.server = server
        self.on_deliveries: Callable[[list[PullDelivery]], None] | None = None
        self._sr_rng = sr_rng
        self._cells = Cells(config.sites_xy_m, config.cell_radius_m)
        self._ul_cqi = CqiByDistance(UPLINK, config.ul_cqi, config.ul_cqi_by_distance)
        self._dl_cqi = CqiByDistance(DOWNLINK, config.dl_cqi, config.dl_cqi_by_distance)
        self._default_bits = [int(self._ul_cqi.bits_per_rb(np.zeros(1))[0]),
                              int(self._dl_cqi.bits_per_rb(np.zeros(1))[0])]
        self.backhaul = Backhaul(bh_rng, config.backhaul_delay_ms, config.backhaul_jitter,
                                 config.backhaul_jitter_ms)
        intervals = outage_intervals_ns("base_station_outages_s", config.base_station_outages_s)
        self._outages = [Outages(intervals) for _ in range(len(self._cells))]
        ul_harq = HarqDraws(ul_rng, config.ul_bler, config.max_retx)
        dl_harq = HarqDraws(dl_rng, config.dl_bler, config.max_retx)
        self._ul = [LinkEngine(UPLINK, config.n_rb, ul_harq,
                               make_scheduler(config.scheduler, config.pf_window_ttis), outages,
                               config.discard_timer_ns, self._ul_sent, self._ul_dropped)
                    for outages in self._outages]
        self._dl = [LinkEngine(DOWNLINK, config.n_rb, dl_harq,
                               make_scheduler(config.scheduler, config.pf_window_ttis), outages,
                               config.discard_timer_ns, self._dl_sent, self._dl_dropped)
                    for outages in self._outages]
        self._preallocated = config.access == "preallocated"
        self._sr_period = config.sr_period_ms
        self._sr_to_pusch = config.grant_delay_ttis + GRANT_TO_PUSCH_TTIS
        self._overhead = config.sdu_overhead_bytes
        self._request_bytes = server.config.request_bytes
        self._decode_ns = config.dl_decode_ttis * TTI_NS
        self._ues: dict[int, LteInterface] = {}
        self._links = [link for cell in zip(self._ul, self._dl, strict=True) for link in cell]
        self._ttis_due: set[int] = set()  # TTIs with a handler scheduled
        self._last_tti = -1  # the last TTI handled: later submissions go to the next one
        self._at_server: dict[int, list[tuple[int, Sdu]]] = {}  # TTI -> (arrival_ns, packet) since the last
        self._decoded: dict[int, list[Sdu]] = {}  # TTI -> responses decoded at its start
        self._dl_last_ns = [0] * len(self._cells)
        self.pushes = Table(*PUSH_COLUMNS)
        self.pulls = Table(*PULL_COLUMNS)
        self._delivered = deliveries.DeliveryRows()
        self._tables = (self.pushes, self.pulls)

    # -- membership and positions -------------------------------------------------------------
    def add_ue(self, node_id: int, on_delivery: Callable[[PullDelivery], None] | None = None) -> LteInterface:
        """Give node `node_id` an LTE radio (no cell until its position is set)."""
        if node_id in self._ues:
            raise ValueError(f"node {node_id} already has an LTE interface")
        offset = int(self._sr_rng.integers(self._sr_period))
        ue = LteInterface(self, node_id, offset, list(self._default_bits), on_delivery)
        self._ues[node_id] = ue
        return ue

    def remove_ue(self, node_id: int) -> None:
        """The node leaves: its queued packets are dropped ("UE removed"), its pulls end undelivered."""
        ue = self._ues.pop(node_id, None)
        if ue is None:
            raise ValueError(f"node {node_id} has no LTE interface")
        ue.removed_ns = self.env.now
        for engine in (*self._ul, *self._dl):
            engine.drop_ue(ue, self.env.now)

    def ue(self, node_id: int) -> LteInterface:
        """The interface of a present node."""
        return self._ues[node_id]

    def set_positions(self, node_ids: np.ndarray, xy_m: np.ndarray) -> None:
        """New positions (n, 2) of nodes; re-attaches each to the nearest cell in range (others ignored)."""
        ids = np.asarray(node_ids).reshape(-1)
        xy = np.asarray(xy_m, dtype=float).reshape(-1, 2)
        if len(ids) != len(xy):
            raise ValueError(f"{len(ids)} node ids but {len(xy)} positions")
        if not len(ids):
            return
        cell, dist_m = self._cells.attach(xy)
        ul_bits = self._ul_cqi.bits_per_rb(dist_m).tolist()
        dl_bits = self._dl_cqi.bits_per_rb(dist_m).tolist()
        cells, xs, ys = cell.tolist(), xy[:, 0].tolist(), xy[:, 1].tolist()
        ues = self._ues
        for i, node in enumerate(ids.tolist()):
            ue = ues.get(node)
            if ue is not None:
                ue.cell, ue.x_m, ue.y_m = cells[i], xs[i], ys[i]
                ue.bits_per_rb = [ul_bits[i], dl_bits[i]]

    def add_base_station_outage(self, start_ns: int, end_ns: int, site: int | None = None) -> None:
        """Take one site (or all) down for [start_ns, end_ns): nothing is sent or received there."""
        for i, outages in enumerate(self._outages):
            if site is None or site == i:
                outages.add(start_ns, end_ns)

    # -- the TTI handler -------------------------------------------------------------------------
    def _due(self, tti: int) -> None:
        """Make sure TTI `tti` (not handled yet) gets its handler."""
        if tti not in self._ttis_due:
            self._ttis_due.add(tti)
            self.env.timeout(tti * TTI_NS - self.env.now).callbacks.append(self._tti)

    def _submit(self, link: LinkEngine, sdu: Sdu, tti: int) -> None:
        """Queue a packet on a link from TTI `tti` on (or the first TTI not handled yet)."""
        tti = max(tti, self._last_tti + 1)
        link.submit(sdu, tti)
        self._due(tti)

    def _tti(self, _event: simpy.Event) -> None:
        """TTI n of every cell: decoded responses, server arrivals since TTI n - 1, then scheduling."""
        n = self.env.now // TTI_NS
        decoded = self._decoded.pop(n, None)
        if decoded:
            self._deliver(decoded, n * TTI_NS)
        for arrival_ns, sdu in sorted(self._at_server.pop(n, ()), key=itemgetter(0)):
            self._reach_server(sdu, arrival_ns)
        self._last_tti = n  # from here on, a new packet waits for TTI n + 1
        for link in self._links:
            if link.has_work(n):
                link.run_tti(n)
        self._ttis_due.discard(n)
        if any(link.backlogged for link in self._links):
            self._due(n + 1)

    # -- uplink ---------------------------------------------------------------------------------
    def _push(self, ue: LteInterface, message: bytes) -> int:
        now = self.env.now
        size = len(message)
        rec = self.pushes.add((ue.node_id, ue.cell, Outcome.PENDING, UNSET, UNSET, 0, now, size, UNSET))
        tile = self.server.tile_of(ue.x_m, ue.y_m)
        self._send_up(ue, Sdu(rec, ue, ue.cell, size + self._overhead, now, (_PUSH, tile, message)))
        return rec

    def _pull(self, ue: LteInterface) -> int:
        now = self.env.now
        rec = self.pulls.add((ue.node_id, ue.cell, Outcome.PENDING, UNSET, UNSET, 0, now, UNSET, UNSET, UNSET,
                              0, 0, 0))
        tile = self.server.tile_of(ue.x_m, ue.y_m)
        size = self._request_bytes + self._overhead
        self._send_up(ue, Sdu(rec, ue, ue.cell, size, now, (_PULL, tile, b"")))
        return rec

    def _send_up(self, ue: LteInterface, sdu: Sdu) -> None:
        if ue.removed_ns is not None:
            raise ValueError(f"node {ue.node_id} was removed from the LTE network")
        now = sdu.created_ns
        if sdu.cell == NO_CELL:
            self._ul_dropped(sdu, now, Outcome.NO_COVERAGE)
            return
        if self._outages[sdu.cell].down_at(now):
            self._ul_dropped(sdu, now, Outcome.BASE_STATION_DOWN)
            return
        first = -(-now // TTI_NS)
        if not self._preallocated:
            first += (ue.sr_offset - first) % self._sr_period + self._sr_to_pusch
        self._submit(self._ul[sdu.cell], sdu, first)

    def _ul_dropped(self, sdu: Sdu, t_ns: int, outcome: Outcome) -> None:
        self._tables[sdu.data[0]].set(sdu.rec, outcome=outcome, end_ns=t_ns,  # type: ignore[index]
                                      ul_retx=sdu.retx)

    def _ul_sent(self, sdu: Sdu) -> None:
        enb_ns = sdu.done_tti * TTI_NS
        if sdu.lost:
            self._ul_dropped(sdu, enb_ns, Outcome.HARQ_EXHAUSTED)
            return
        arrival_ns = enb_ns + self.backhaul.next()
        tti = -(-arrival_ns // TTI_NS)  # handled at the first TTI start at or after the arrival
        self._at_server.setdefault(tti, []).append((arrival_ns, sdu))
        self._due(tti)

    def _reach_server(self, sdu: Sdu, now: int) -> None:
        """The packet reaches the server at `now` (at most a TTI ago): a push is stored, a pull served."""
        enb_ns = sdu.done_tti * TTI_NS
        kind, tile, message = sdu.data  # type: ignore[misc]
        t_down = self._outages[sdu.cell].first_down_in(sdu.created_ns, enb_ns)
        if t_down is not None:
            self._ul_dropped(sdu, t_down, Outcome.BASE_STATION_DOWN)
            return
        removed = sdu.ue.removed_ns
        if removed is not None and removed < enb_ns:
            self._ul_dropped(sdu, removed, Outcome.UE_REMOVED)
            return
        if kind == _PUSH:
            outcome = self.server.store(sdu.ue.node_id, tile, sdu.created_ns, now, message)
            server_ns = UNSET if outcome == Outcome.SERVER_DOWN else now
            self.pushes.set(sdu.rec, enb_ns=enb_ns, ul_retx=sdu.retx, server_ns=server_ns, outcome=outcome,
                            end_ns=now)
        else:
            self.pulls.set(sdu.rec, enb_ns=enb_ns, ul_retx=sdu.retx)
            self._serve(sdu, tile, now)

    # -- server and downlink --------------------------------------------------------------------
    def _serve(self, request: Sdu, tile: Tile, now: int) -> None:
        ue: LteInterface = request.ue  # type: ignore[assignment]
        rec = request.rec
        response = self.server.serve(ue.node_id, tile, now)
        if response is None:
            self.pulls.set(rec, outcome=Outcome.SERVER_DOWN, end_ns=now)
            return
        if ue.removed_ns is not None:  # before now, or since (the response would be dropped with it)
            self.pulls.set(rec, served_ns=now, outcome=Outcome.UE_REMOVED, end_ns=max(now, ue.removed_ns))
            return
        cell = ue.cell
        if cell == NO_CELL:
            self.pulls.set(rec, served_ns=now, outcome=Outcome.NO_COVERAGE, end_ns=now)
            return
        # the server-to-eNB link is first in, first out: a response never overtakes an earlier one
        t_enb = max(now + self.backhaul.next(), self._dl_last_ns[cell])
        self._dl_last_ns[cell] = t_enb
        self.pulls.set(rec, served_ns=now, dl_enb_ns=t_enb, n_messages=response.count,
                       response_bytes=response.size_bytes)
        sdu = Sdu(rec, ue, cell, response.size_bytes + self._overhead, t_enb, response)
        self._submit(self._dl[cell], sdu, -(-t_enb // TTI_NS))

    def _dl_dropped(self, sdu: Sdu, t_ns: int, outcome: Outcome) -> None:
        self.pulls.set(sdu.rec, dl_retx=sdu.retx, outcome=outcome, end_ns=t_ns)

    def _dl_sent(self, sdu: Sdu) -> None:
        t = sdu.done_tti * TTI_NS + self._decode_ns
        if sdu.lost:
            self._dl_dropped(sdu, t, Outcome.HARQ_EXHAUSTED)
            return
        tti = t // TTI_NS  # the decode delay is whole TTIs
        self._decoded.setdefault(tti, []).append(sdu)
        self._due(tti)

    def _deliver(self, decoded: list[Sdu], now: int) -> None:
        """Hand every response decoded at this instant to its UE (and the batch to `on_deliveries`)."""
        delivered = []
        for sdu in decoded:
            ue: LteInterface = sdu.ue  # type: ignore[assignment]
            t_down = self._outages[sdu.cell].first_down_in(sdu.created_ns, now)
            if t_down is not None:
                self._dl_dropped(sdu, t_down, Outcome.BASE_STATION_DOWN)
                continue
            if ue.removed_ns is not None:
                self._dl_dropped(sdu, ue.removed_ns, Outcome.UE_REMOVED)
                continue
            rec = sdu.rec
            self.pulls.set(rec, dl_retx=sdu.retx, delivered_ns=now, outcome=Outcome.DELIVERED, end_ns=now)
            pull_ns, served_ns = self.pulls.get(rec, "pull_ns"), self.pulls.get(rec, "served_ns")
            response: PullResponse = sdu.data  # type: ignore[assignment]
            messages = response.messages()
            self._delivered.add(ue.node_id, rec, served_ns, pull_ns, now, tuple(messages))
            delivery = PullDelivery(ue.node_id, rec, pull_ns, served_ns, now, messages)
            if ue.on_delivery is not None:
                ue.on_delivery(delivery)
            delivered.append(delivery)
        if delivered and self.on_deliveries is not None:
            self.on_deliveries(delivered)

    # -- records ----------------------------------------------------------------------------------
    @property
    def deliveries(self) -> deliveries.DeliveryRows:
        """One row per delivered message (`DELIVERY_COLUMNS`), read like a `Table`."""
        return self._delivered

    def _expire(self) -> None:
        for engine in (*self._ul, *self._dl):
            engine.expire(self.env.now)

    def push_table(self) -> dict[str, np.ndarray]:
        """One row per push (columns for `pandas.DataFrame`); adds `uplink_ns` = server - push."""
        self._expire()
        table = self.pushes.to_columns()
        table["uplink_ns"] = np.where(table["server_ns"] >= 0, table["server_ns"] - table["push_ns"], UNSET)
        return table

    def pull_table(self) -> dict[str, np.ndarray]:
        """One row per pull; adds `round_trip_ns` = delivered - pull."""
        self._expire()
        table = self.pulls.to_columns()
        done = table["delivered_ns"] >= 0
        table["round_trip_ns"] = np.where(done, table["delivered_ns"] - table["pull_ns"], UNSET)
        return table

    def delivery_table(self) -> dict[str, np.ndarray]:
        """One row per delivered message: its times, plus uplink, server wait, downlink and age (ns)."""
        table = self._delivered.to_columns()
        table["uplink_ns"] = table["server_ns"] - table["push_ns"]
        table["server_wait_ns"] = table["served_ns"] - table["server_ns"]
        table["downlink_ns"] = table["delivered_ns"] - table["served_ns"]
        table["age_ns"] = table["delivered_ns"] - table["push_ns"]
        return table

