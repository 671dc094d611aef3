"""The LTE V2N network: UEs attach to cells and carry payloads to and from the core network.

The LTE layer carries bytes: `send_up` takes a payload of a given size from a UE to the eNB and over
the backhaul to the core network's side (the `endpoint`, e.g. the relay protocol of `radios.relay`),
`send_down` takes one from there back over the backhaul and the downlink to a UE. What a payload means
is the endpoint's business; the network reports when each one arrived or why it was lost.

Path up: `send_up` -> uplink buffer -> SR at the UE's next SR occasion (per-UE offset), grant
`grant_delay_ttis` later, PUSCH 4 TTIs after the grant (or, with pre-allocated access, the first TTI at
or after the data) -> RB scheduling and HARQ (`link`) -> eNB -> backhaul -> `endpoint.uplink_arrived`.
Path down: `send_down` -> backhaul (first in, first out) -> first TTI at or after it reaches the eNB,
HARQ, then `dl_decode_ttis` before `endpoint.downlink_arrived`.

With the defaults and no load, the time from the UE to the core network is (see `expected_uplink_ms`)
  SR wait (uniform over the 10 ms period: 5 ms) + grant 3 + n+4 4 + transmission 1
  + 8 ms x E[retransmissions | delivered] (0.886 ms at BLER 0.1, 3 retx) + backhaul 2.25 = 16.1 ms,
and (`expected_downlink_ms`) a payload within one transport block takes backhaul 2.25 + wait for the
TTI 0.5 + 1 + decode 4 + HARQ 0.886 = 8.6 ms from the core network to the UE.

Timing conventions: an SR (or a pre-allocated PUSCH) can use a subframe that starts at or after the
data arrives; the eNB has an uplink transport block at the end of its TTI. No handover: a packet is
finished by the cell it was queued in; attachment (nearest site in range) follows each
`set_positions`. Every payload ends with one report: arrived, or lost with an `Outcome`.

TTIs: the TTIs in which something happens run in a plain loop (`radios.lte.ttis`), for every cell
and both directions, up to the present whenever the network is called and once per SimPy window. TTI
n hands out the payloads decoded at its start, gives the endpoint, in time order, the packets that
reached it since the previous TTI (at their exact arrival instants: an endpoint that is pure
bookkeeping, like the relay server, sees no difference), then schedules each link's TTI n.
"""

from __future__ import annotations

from operator import itemgetter
from typing import Protocol

import numpy as np
import simpy

from radios.lte.backhaul import Backhaul, mean_delay_ms
from radios.lte.cells import NO_CELL, Cells
from radios.lte.config import LteConfig
from radios.lte.constants import GRANT_TO_PUSCH_TTIS, HARQ_RTT_TTIS, TTI_NS
from radios.lte.harq import HarqDraws, mean_retx_delivered
from radios.lte.link import LinkEngine, Sdu
from radios.lte.phy import DOWNLINK, UPLINK, CqiByDistance
from radios.lte.scheduler import make_scheduler
from radios.lte.ttis import TtiLoop
from radios.outages import Outages, outage_intervals_ns
from radios.outcomes import Outcome


class Endpoint(Protocol):
    """The core network's side of the LTE layer: told what arrived when and what was lost why."""

    def uplink_arrived(self, sdu: Sdu, arrival_ns: int) -> None:
        """`sdu` (decoded at the eNB at `sdu.decoded_ns`) reached the core network at `arrival_ns`."""

    def uplink_lost(self, sdu: Sdu, t_ns: int, outcome: Outcome) -> None:
        """`sdu` never reaches the core network: lost at `t_ns` for `outcome`."""

    def downlink_arrived(self, sdus: list[Sdu], now_ns: int) -> None:
        """Every downlink payload the UEs decoded at `now_ns`, in one batch."""

    def downlink_lost(self, sdu: Sdu, t_ns: int, outcome: Outcome) -> None:
        """`sdu` never reaches its UE: lost at `t_ns` for `outcome`."""


class LteInterface:
    """One node's LTE radio: its cell, position (as last pushed), link rates and SR offset."""

    __slots__ = ("bits_per_rb", "cell", "node_id", "removed_ns", "sr_offset", "x_m", "y_m")

    def __init__(self, node_id: int, sr_offset: int, bits_per_rb: list[int]) -> None:
        self.node_id = node_id
        self.sr_offset = sr_offset
        self.bits_per_rb = bits_per_rb
        self.cell = NO_CELL
        self.x_m = 0.0
        self.y_m = 0.0
        self.removed_ns: int | None = None


def _generators(seed: np.random.SeedSequence | np.random.Generator, n: int) -> list[np.random.Generator]:
    if isinstance(seed, np.random.SeedSequence):
        return [np.random.default_rng(s) for s in seed.spawn(n)]
    if isinstance(seed, np.random.Generator):
        return seed.spawn(n)
    raise TypeError(f"seed must be a numpy SeedSequence or Generator, not {type(seed).__name__}")


def expected_uplink_ms(config: LteConfig) -> float:
    """Unloaded mean UE-to-core latency for data arriving uniformly in time (module docstring)."""
    if config.access == "preallocated":
        access = 0.5
    else:
        access = config.sr_period_ms / 2 + config.grant_delay_ttis + GRANT_TO_PUSCH_TTIS
    harq = HARQ_RTT_TTIS * mean_retx_delivered(config.ul_bler, config.max_retx)
    return access + 1 + harq + _backhaul_ms(config)


def expected_downlink_ms(config: LteConfig) -> float:
    """Unloaded mean core-to-UE latency of a payload that fits one transport block."""
    harq = HARQ_RTT_TTIS * mean_retx_delivered(config.dl_bler, config.max_retx)
    return _backhaul_ms(config) + 0.5 + 1 + config.dl_decode_ttis + harq


def _backhaul_ms(config: LteConfig) -> float:
    return mean_delay_ms(config.backhaul_delay_ms, config.backhaul_jitter, config.backhaul_jitter_ms)


class LteNetwork:
    """Cells, their uplink/downlink engines and the UEs; reports every payload to `endpoint`."""

    def __init__(self, env: simpy.Environment, config: LteConfig,
                 seed: np.random.SeedSequence | np.random.Generator) -> None:
        sr_rng, ul_rng, dl_rng, bh_rng = _generators(seed, 4)
        self.env = env
        self.config = config
        self.endpoint: Endpoint | None = None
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
        self._ul = self._engines(UPLINK, HarqDraws(ul_rng, config.ul_bler, config.max_retx))
        self._dl = self._engines(DOWNLINK, HarqDraws(dl_rng, config.dl_bler, config.max_retx))
        self._preallocated = config.access == "preallocated"
        self._sr_period = config.sr_period_ms
        self._sr_to_pusch = config.grant_delay_ttis + GRANT_TO_PUSCH_TTIS
        self._overhead = config.sdu_overhead_bytes
        self._decode_ns = config.dl_decode_ttis * TTI_NS
        self._ues: dict[int, LteInterface] = {}
        self._links = [link for cell in zip(self._ul, self._dl, strict=True) for link in cell]
        self._loop = TtiLoop(env, self._tti)
        self._last_tti = -1  # the last TTI past its endpoint phase: later submissions go to the next one
        self._at_core: dict[int, list[tuple[int, Sdu]]] = {}  # TTI -> (arrival_ns, packet) since the last
        self._decoded: dict[int, list[Sdu]] = {}  # TTI -> downlink payloads decoded at its start
        self._dl_last_ns = [0] * len(self._cells)

    def _engines(self, direction: int, harq: HarqDraws) -> list[LinkEngine]:
        """One link engine per cell in `direction`, sharing that direction's HARQ draws."""
        config = self.config
        sent, dropped = (self._ul_sent, self._ul_dropped) if direction == UPLINK else (self._dl_sent,
                                                                                        self._dl_dropped)
        return [LinkEngine(direction, config.n_rb, harq, make_scheduler(config.scheduler, config.pf_window_ttis),
                           outages, config.discard_timer_ns, sent, dropped) for outages in self._outages]

    # -- membership and positions -------------------------------------------------------------
    def add_ue(self, node_id: int) -> LteInterface:
        """Give node `node_id` an LTE radio (no cell until its position is set)."""
        if node_id in self._ues:
            raise ValueError(f"node {node_id} already has an LTE interface")
        offset = int(self._sr_rng.integers(self._sr_period))
        ue = LteInterface(node_id, offset, list(self._default_bits))
        self._ues[node_id] = ue
        return ue

    def remove_ue(self, node_id: int) -> None:
        """The node leaves: its queued packets, up and down, are lost ("UE removed")."""
        ue = self._ues.pop(node_id, None)
        if ue is None:
            raise ValueError(f"node {node_id} has no LTE interface")
        now = self._loop.sync()
        ue.removed_ns = now
        for engine in (*self._ul, *self._dl):
            engine.drop_ue(ue, now)

    def ue(self, node_id: int) -> LteInterface:
        """The interface of a present node (ValueError naming it if it has none)."""
        ue = self._ues.get(node_id)
        if ue is None:
            raise ValueError(f"node {node_id} has no LTE interface (never added, or removed)")
        return ue

    def set_positions(self, node_ids: np.ndarray, xy_m: np.ndarray) -> None:
        """New positions (n, 2) of nodes; re-attaches each to the nearest cell in range (others ignored)."""
        ids = np.asarray(node_ids).reshape(-1)
        xy = np.asarray(xy_m, dtype=float).reshape(-1, 2)
        if len(ids) != len(xy):
            raise ValueError(f"{len(ids)} node ids but {len(xy)} positions")
        if not len(ids):
            return
        self._loop.sync()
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
        self._loop.sync()
        for i, outages in enumerate(self._outages):
            if site is None or site == i:
                outages.add(start_ns, end_ns)

    # -- the TTIs -------------------------------------------------------------------------------
    @property
    def now_ns(self) -> int:
        """The current instant (inside a TTI, e.g. in an endpoint's callback: that TTI's start)."""
        return self._loop.now_ns

    def sync(self) -> int:
        """Run the TTIs that start before `env.now` (the records are then up to date); returns `now_ns`."""
        return self._loop.sync()

    def _submit(self, link: LinkEngine, sdu: Sdu, tti: int) -> None:
        """Queue a packet on a link from TTI `tti` on (or the first TTI not handled yet)."""
        tti = max(tti, self._last_tti + 1)
        link.submit(sdu, tti)
        self._loop.due(tti)

    def _tti(self, n: int) -> None:
        """TTI n of every cell: decoded downlink payloads, core arrivals since TTI n - 1, then scheduling."""
        decoded = self._decoded.pop(n, None)
        if decoded:
            self._deliver(decoded, n * TTI_NS)
        for arrival_ns, sdu in sorted(self._at_core.pop(n, ()), key=itemgetter(0)):
            self._reach_core(sdu, arrival_ns)
        self._last_tti = n  # from here on, a new packet waits for TTI n + 1
        backlogged = [link.run_tti(n) for link in self._links]  # every link, in a fixed order
        if any(backlogged):
            self._loop.due(n + 1)

    # -- uplink ---------------------------------------------------------------------------------
    def send_up(self, ue: LteInterface, size_bytes: int, tag: object) -> Sdu:
        """Carry `size_bytes` of payload (plus the per-packet overhead) from `ue` to the core network
        now; `tag` is the sender's own, handed back with the packet's report."""
        if ue.removed_ns is not None:
            raise ValueError(f"node {ue.node_id} was removed from the LTE network")
        now = self._loop.sync()
        sdu = Sdu(tag, ue, ue.cell, size_bytes + self._overhead, now)
        if sdu.cell == NO_CELL:
            self._ul_dropped(sdu, now, Outcome.NO_COVERAGE)
        elif self._outages[sdu.cell].down_at(now):
            self._ul_dropped(sdu, now, Outcome.BASE_STATION_DOWN)
        else:
            first = -(-now // TTI_NS)
            if not self._preallocated:
                first += (ue.sr_offset - first) % self._sr_period + self._sr_to_pusch
            self._submit(self._ul[sdu.cell], sdu, first)
        return sdu

    def _ul_dropped(self, sdu: Sdu, t_ns: int, outcome: Outcome) -> None:
        self.endpoint.uplink_lost(sdu, t_ns, outcome)  # type: ignore[union-attr]

    def _ul_sent(self, sdu: Sdu) -> None:
        if sdu.lost:
            self._ul_dropped(sdu, sdu.decoded_ns, Outcome.HARQ_EXHAUSTED)
            return
        arrival_ns = sdu.decoded_ns + self.backhaul.next()
        tti = -(-arrival_ns // TTI_NS)  # handled at the first TTI start at or after the arrival
        self._at_core.setdefault(tti, []).append((arrival_ns, sdu))
        self._loop.due(tti)

    def _reach_core(self, sdu: Sdu, now: int) -> None:
        """The packet reaches the core network at `now` (at most a TTI ago), unless its cell went down
        or its UE left before the eNB had it."""
        enb_ns = sdu.decoded_ns
        t_down = self._outages[sdu.cell].first_down_in(sdu.created_ns, enb_ns)
        if t_down is not None:
            self._ul_dropped(sdu, t_down, Outcome.BASE_STATION_DOWN)
            return
        removed = sdu.ue.removed_ns  # type: ignore[attr-defined]
        if removed is not None and removed < enb_ns:
            self._ul_dropped(sdu, removed, Outcome.UE_REMOVED)
            return
        self.endpoint.uplink_arrived(sdu, now)  # type: ignore[union-attr]

    # -- downlink -------------------------------------------------------------------------------
    def send_down(self, ue: LteInterface, size_bytes: int, tag: object, now: int) -> int | None:
        """Carry `size_bytes` of payload from the core network to `ue`, sent at `now` (an arrival
        instant `uplink_arrived` reported: at most a TTI ago); returns when it reaches the eNB, or None
        if it is lost at once (reported to the endpoint: UE gone or out of coverage)."""
        cell = ue.cell
        size = size_bytes + self._overhead
        if ue.removed_ns is not None:  # before now, or since (the payload would be dropped with it)
            self._dl_dropped(Sdu(tag, ue, cell, size, now), max(now, ue.removed_ns), Outcome.UE_REMOVED)
            return None
        if cell == NO_CELL:
            self._dl_dropped(Sdu(tag, ue, cell, size, now), now, Outcome.NO_COVERAGE)
            return None
        # the core-to-eNB link is first in, first out: a payload never overtakes an earlier one
        t_enb = max(now + self.backhaul.next(), self._dl_last_ns[cell])
        self._dl_last_ns[cell] = t_enb
        self._submit(self._dl[cell], Sdu(tag, ue, cell, size, t_enb), -(-t_enb // TTI_NS))
        return t_enb

    def _dl_dropped(self, sdu: Sdu, t_ns: int, outcome: Outcome) -> None:
        self.endpoint.downlink_lost(sdu, t_ns, outcome)  # type: ignore[union-attr]

    def _dl_sent(self, sdu: Sdu) -> None:
        t = sdu.decoded_ns + self._decode_ns
        if sdu.lost:
            self._dl_dropped(sdu, t, Outcome.HARQ_EXHAUSTED)
            return
        tti = t // TTI_NS  # the decode delay is whole TTIs
        self._decoded.setdefault(tti, []).append(sdu)
        self._loop.due(tti)

    def _deliver(self, decoded: list[Sdu], now: int) -> None:
        """Hand every payload decoded at this instant to the endpoint in one batch (unless its cell went
        down or its UE left since it reached the eNB)."""
        delivered = []
        for sdu in decoded:
            t_down = self._outages[sdu.cell].first_down_in(sdu.created_ns, now)
            if t_down is not None:
                self._dl_dropped(sdu, t_down, Outcome.BASE_STATION_DOWN)
            elif sdu.ue.removed_ns is not None:  # type: ignore[attr-defined]
                self._dl_dropped(sdu, sdu.ue.removed_ns, Outcome.UE_REMOVED)  # type: ignore[attr-defined]
            else:
                delivered.append(sdu)
        if delivered:
            self.endpoint.downlink_arrived(delivered, now)  # type: ignore[union-attr]

    def expire(self) -> None:
        """Apply the PDCP discard timer to every queued packet now (before records are read)."""
        now = self._loop.sync()
        for engine in (*self._ul, *self._dl):
            engine.expire(now)
