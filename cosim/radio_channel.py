"""Awareness messages over the modelled radios: IEEE 802.11p broadcast (V2V) and LTE via the relay server (V2N),
or any technology registered in `cosim.technologies`.

Type 1 OBUs broadcast over 802.11p; type 2 push to the edge relay server and pull their area
from it; type 3 do both and relay between the two (Table I, scenario 3: C -> BS -> relay -> BS
-> B -> A): a type-3 vehicle piggybacks, in its next 802.11p broadcast, the fresh messages it
pulled over LTE from senders it does not hear directly over 802.11p, and, in its next push,
the fresh messages it heard over 802.11p from senders it does not hear over LTE. Piggybacked
messages keep their sender and timestamp, travel without Q-tables, are never piggybacked again,
and each (relay, message) is forwarded at most once. A frame fits the largest payload of every radio
its sender has (802.11p: one MSDU): a `qtable` message carries its most visited entries that fit, a
relay's piggybacks what room is left. Every vehicle sends at its own fixed offset
within the SUMO step (drawn by the application), so beacons are not synchronised.

Accounting: the channel keeps a few counters (one increment per send, or per batch, never a record per
message) of what it loses on the way (a sender that left before its send time, relay queue entries
superseded, stale, over the cap or left behind by a relay that left) and of the (receiver, message)
pairs it hands to the application per path; `cosim.accounting` puts them beside the radios' records at
the end of the run.
"""

from __future__ import annotations

from collections.abc import Callable, Generator

import numpy as np
import simpy

from cosim.appconfig import CommConfig
from cosim.awareness import Frames, take_rows
from cosim.channels import Deliveries, frame_pairs
from cosim.codec import decode, encode, q_entry_room
from cosim.fleet import NodeSlots
from cosim.kinematics import Kinematics
from cosim.knowledge import Route
from cosim.metrics import CommMetrics
from cosim.obu import OBU_TECHNOLOGIES, draw_obus
from cosim.relaying import Piggyback, RelayQueues
from cosim.seeding import component_rng
from cosim.technologies import TECHNOLOGIES, Arrival, RadioTechnology

NEVER = -1


def _by_obu(carries: Callable[[tuple[str, ...]], bool]) -> np.ndarray:
    """A lookup by OBU type number: `carries(technologies)` of each type (False for numbers without one)."""
    table = np.zeros(max(OBU_TECHNOLOGIES) + 1, dtype=bool)
    for obu, technologies in OBU_TECHNOLOGIES.items():
        table[obu] = carries(technologies)
    return table


def _max_payload_by_obu(technologies: dict[str, RadioTechnology]) -> np.ndarray:
    """Bytes a frame may have, by OBU type number: the smallest largest payload of the type's radios."""
    table = np.full(max(OBU_TECHNOLOGIES) + 1, np.iinfo(np.int64).max, dtype=np.int64)
    for obu, names in OBU_TECHNOLOGIES.items():
        limits = [technologies[name].max_payload_bytes for name in names if name in technologies]
        table[obu] = min((limit for limit in limits if limit is not None), default=table[obu])
    return table


class RadioChannel:
    """Routes each learner's message over the technologies of its OBU; `drain` returns what arrived."""

    ideal = False

    def __init__(self, env: simpy.Environment, config: CommConfig, seed: int, step_ns: int,
                 freshness_ns: int) -> None:
        self.env = env
        self.step_ns = step_ns
        self._offset_rng = component_rng(seed, "send-offsets")
        self.config = config
        self._obu_rng = component_rng(seed, "obu")
        self.technologies: dict[str, RadioTechnology] = {
            name: kind.factory(env, config, seed) for name, kind in TECHNOLOGIES.items()}
        self._carries = {name: _by_obu(lambda techs, name=name: name in techs) for name in self.technologies}
        self._relays = _by_obu(lambda techs: config.relay and len(techs) > 1)  # OBU types that relay
        self._max_payload = _max_payload_by_obu(self.technologies)
        #: The paths a delivery takes: each technology's direct one, and relayed.
        self.paths = (*(t.route for t in self.technologies.values()), Route.RELAYED)
        self._decoded: dict = {}  # the decode memo: one parse per distinct payload
        self._freshness_ns = freshness_ns  # what a relay forwards: at most this old (the application's window)
        self._slots = NodeSlots()
        self.obu = np.zeros(0, dtype=np.int8)
        self.node = np.zeros(0, dtype=np.int64)
        self.offset_ns = np.zeros(0, dtype=np.int64)
        # Relay bookkeeping, dense over slots, per technology: when a relay last heard a sender directly on
        # it, and the newest timestamp it forwarded for that sender.
        self._heard = {name: np.zeros((0, 0), dtype=np.int64) for name in self.technologies}
        self._forwarded = np.zeros((0, 0), dtype=np.int64)
        self.relays = {f"relayed_to_{name}": RelayQueues(freshness_ns, config.relay_max_messages,
                                                         technology.max_payload_bytes)
                       for name, technology in self.technologies.items()}
        #: Per OBU type number, its radios in send order, each with the name and the queues of what relays
        #: forward to it.
        self._radios = [tuple((technology, f"relayed_to_{name}", self.relays[f"relayed_to_{name}"])
                              for name, technology in self.technologies.items() if self._carries[name][obu])
                        for obu in range(max(OBU_TECHNOLOGIES) + 1)]
        # Accounting (cosim.accounting): messages handed to the channel, those whose sender left before its
        # send time, the send times of the last batch (those after the end are pending), the relay queues'
        # fates, and the (receiver, message) pairs handed to the application, by path.
        self.generated = 0
        self.to_radios = 0
        self.sender_left = 0
        self.last_send_ns = np.zeros(0, dtype=np.int64)
        self.handed_over = np.zeros(len(Route), dtype=np.int64)

    def technology(self, name: str) -> RadioTechnology:
        """The registered technology `name` of this channel (e.g. "80211p", "lte")."""
        return self.technologies[name]

    # --- membership and positions -----------------------------------------------------------------

    def _ensure(self, capacity: int) -> None:
        old = self.obu.size
        if capacity <= old:
            return
        grow = capacity - old
        self.obu = np.concatenate([self.obu, np.zeros(grow, np.int8)])
        self.node = np.concatenate([self.node, np.full(grow, -1, np.int64)])
        self.offset_ns = np.concatenate([self.offset_ns, np.zeros(grow, np.int64)])
        pad = ((0, grow), (0, grow))
        self._heard = {name: np.pad(table, pad, constant_values=NEVER) for name, table in self._heard.items()}
        self._forwarded = np.pad(self._forwarded, pad, constant_values=NEVER)
        for queues in self.relays.values():
            queues.grow(capacity)

    def attach(self, slots: np.ndarray, node_ids: np.ndarray) -> None:
        """Each new learner gets an OBU drawn with the scenario's shares, and its radios."""
        self._ensure(int(slots.max()) + 1)
        obus = draw_obus(slots.size, self.config.obu_shares, self._obu_rng)
        self.obu[slots] = obus
        self.node[slots] = node_ids
        self._slots.add(node_ids, slots)
        self.offset_ns[slots] = self._offset_rng.integers(0, self.step_ns, slots.size)
        for table in (*self._heard.values(), self._forwarded):
            table[slots, :] = NEVER
            table[:, slots] = NEVER
        for slot, node, obu in zip(slots.tolist(), node_ids.tolist(), obus.tolist(), strict=True):
            for name, technology in self.technologies.items():
                if self._carries[name][obu]:
                    technology.add(node)
            if self._relays[obu]:
                for queues in self.relays.values():
                    queues.open(slot)

    def detach(self, slots: np.ndarray) -> None:
        for slot in slots.tolist():
            node, obu = int(self.node[slot]), int(self.obu[slot])
            for name, technology in self.technologies.items():
                if self._carries[name][obu]:
                    technology.remove(node)
            for queues in self.relays.values():
                queues.close(slot)
            self._slots.remove(self.node[[slot]])
            self.obu[slot] = 0
            self.node[slot] = -1

    def move(self, kin: Kinematics, rows: np.ndarray, slots: np.ndarray) -> None:
        """Push this step's positions to every technology (constant until the next step)."""
        obu = self.obu[slots]
        xy = kin.xy_m[rows]
        for name, technology in self.technologies.items():
            carries = self._carries[name][obu]
            if carries.any():
                technology.set_positions(self.node[slots[carries]], xy[carries])

    def send_offsets_ns(self, slots: np.ndarray) -> np.ndarray:
        """Each learner's fixed send offset, uniform within a SUMO step (its position is constant there)."""
        return self.offset_ns[slots]

    # --- sending ----------------------------------------------------------------------------------

    def exchange(self, now_ns: int, slots: np.ndarray, messages: Frames) -> None:
        """Send each learner's frame (one per slot) at its own timestamp (its offset within this step)."""
        payloads = encode(self._fitting(slots, messages))
        send_ns = messages.rows["timestamp_ns"]
        self.generated += slots.size
        self.last_send_ns = send_ns
        relays = np.flatnonzero(self._relays[self.obu[slots]])
        own_bytes = np.fromiter(map(len, payloads), dtype=np.int64, count=len(payloads))
        piggybacks = {name: queues.piggybacks(messages, slots, send_ns, own_bytes, relays)
                      for name, queues in self.relays.items()}
        in_turn = np.argsort(send_ns, kind="stable")
        rows = in_turn.tolist()
        self.env.process(self._send_in_turn(slots[in_turn].tolist(), [payloads[i] for i in rows],
                                            send_ns[in_turn].tolist(), rows, piggybacks))

    def _fitting(self, slots: np.ndarray, messages: Frames) -> Frames:
        """The own frames, each Q-table cut to its most visited entries that fit its sender's radios."""
        q = messages.q
        if q is None or not q.row.size:
            return messages
        room = q_entry_room(q, slots.size, self._max_payload[self.obu[slots]])
        if (np.bincount(q.row, minlength=slots.size) <= room).all():
            return messages
        return Frames.own(messages.rows, q.most_visited(room))

    def _send_in_turn(self, slots: list[int], frames: list[bytes], send_ns: list[int], rows: list[int],
                      piggybacks: dict[str, dict[int, Piggyback]]) -> Generator:
        """One handler for the sends of an update: each frame (row `rows[i]` of the update's messages) at
        its own instant, in time order (the 802.11p ones then contend for the medium with their own
        CSMA/CA from that instant)."""
        for slot, frame, t_ns, k in zip(slots, frames, send_ns, rows, strict=True):
            if t_ns > self.env.now:
                yield self.env.timeout(t_ns - self.env.now)
            self._send(slot, frame, k, piggybacks)

    def _send(self, slot: int, frame: bytes, k: int, piggybacks: dict[str, dict[int, Piggyback]]) -> None:
        """Row `k`'s frame on each technology of its OBU, with what the relay (if it is one) forwards there."""
        node = int(self.node[slot])
        if node < 0:  # left the road before its send time
            self.sender_left += 1
            return
        self.to_radios += 1
        for technology, queue, queues in self._radios[self.obu[slot]]:
            piggyback = piggybacks[queue].get(k)  # None: not a relay, or nothing queued
            technology.send(node, frame if piggyback is None else
                            queues.forward(slot, frame, piggyback, self._forwarded[slot]))

    # --- receiving --------------------------------------------------------------------------------

    def drain(self) -> list[Deliveries]:
        """Everything received since the last update, technology by technology (the relays queue what they
        will forward meanwhile).

        The application runs every t_u (Algorithm 1), so what arrived in between is used at the update
        after its arrival, never before: batching the hand-over changes no outcome and saves the
        per-frame overhead.
        """
        out = []
        for name, technology in self.technologies.items():
            arrivals = technology.take()
            if any(a.payloads for a in arrivals):
                out.append(self._hand_over(name, technology.route, arrivals))
        return out

    def _pairs(self, arrivals: list[Arrival]) -> tuple[Frames, np.ndarray, np.ndarray, np.ndarray]:
        """The parsed rows of the distinct payloads of `arrivals` (the same bytes pulled by many receivers
        are parsed and kept once) and their (receiver, row) pairs: every receiver of an arrival (an index
        into their concatenation) with every row of its payloads, in that order, and which pairs came through
        a relay (a piggybacked row, or a payload a relay pushed for its sender)."""
        payloads = [p for a in arrivals for p in a.payloads]
        distinct = {payload: i for i, payload in enumerate(dict.fromkeys(payloads))}
        frame = np.fromiter(map(distinct.__getitem__, payloads), np.int64, len(payloads))
        parsed = decode(list(distinct), self._decoded)
        carried = parsed.sizes[frame]  # rows of each payload as received
        per_arrival = np.fromiter((len(a.payloads) for a in arrivals), dtype=np.int64, count=len(arrivals))
        rows = np.bincount(np.repeat(np.arange(len(arrivals)), per_arrival), weights=carried,
                           minlength=len(arrivals)).astype(np.int64)
        fanout = np.fromiter((a.receivers.size for a in arrivals), dtype=np.int64, count=len(arrivals))
        receiver, received = frame_pairs(fanout, rows)
        # received row -> parsed row: the k-th row of a payload is the k-th of its distinct frame's
        first = np.cumsum(carried) - carried
        record = np.repeat(parsed.heads[frame] - first, carried)[received] + received
        relayed = parsed.relayed[record]
        if any(a.relayed is not None for a in arrivals):
            pushed = np.concatenate([np.zeros(len(a.payloads), bool) if a.relayed is None else a.relayed
                                     for a in arrivals])
            relayed |= np.repeat(pushed, carried)[received]
        return parsed, receiver, record, relayed

    def _hand_over(self, name: str, route: Route, arrivals: list[Arrival]) -> Deliveries:
        """The pairs of what arrived on technology `name`: a payload's head is its sender's own message, the
        rest piggybacked, unless the whole payload came through a relay (counted by path)."""
        parsed, receiver, record, relayed = self._pairs(arrivals)
        direct = int(np.count_nonzero(~relayed))
        self.handed_over[route] += direct
        self.handed_over[Route.RELAYED] += receiver.size - direct
        receivers = np.concatenate([a.receivers for a in arrivals])
        if self.config.relay:
            for target in self.technologies:
                if target != name:
                    self._queue_for_relay(receivers, receiver, parsed, record, relayed, name, target)
        arrival_ns = np.concatenate([a.arrival_ns for a in arrivals])
        paths = np.where(relayed, Route.RELAYED, route).astype(np.int8)
        return Deliveries(receivers[receiver], parsed, record, arrival_ns[receiver], paths)

    def _queue_for_relay(self, receivers: np.ndarray, receiver: np.ndarray, parsed: Frames, record: np.ndarray,
                         relayed: np.ndarray, source: str, target: str) -> None:
        """Note who each relay among the receivers heard on `source`; queue for `target` the messages whose
        sender it does not hear there itself (never a relayed one). Pair k: node `receivers[receiver[k]]`
        got row `record[k]`, relayed if `relayed[k]`."""
        relay_of = self._slots.slots_of(receivers)  # per receiver, before the pairs
        obu = self.obu[relay_of]
        dual = (relay_of >= 0) & self._relays[obu] & self._carries[target][obu]
        if not dual.any():
            return
        rec = parsed.rows
        sender_of = self._slots.slots_of(rec["sender_id"])
        pair = np.flatnonzero(dual[receiver] & ~relayed)
        pair = pair[sender_of[record[pair]] >= 0]
        relay, record = relay_of[receiver[pair]], record[pair]
        sender, ts = sender_of[record], rec["timestamp_ns"][record]
        np.maximum.at(self._heard[source], (relay, sender), ts)
        last_other = self._heard[target][relay, sender]
        unheard = (last_other == NEVER) | (self.env.now - last_other > self._freshness_ns)
        forward = np.flatnonzero(unheard & (ts > self._forwarded[relay, sender]) & (sender != relay))
        if forward.size == 0:
            return
        # copies of the rows: the relay keeps them, not the received frame
        self.relays[f"relayed_to_{target}"].put(relay[forward], sender[forward], ts[forward],
                                                take_rows(rec, record[forward]))

    # --- metrics ----------------------------------------------------------------------------------

    @property
    def sent(self) -> dict[str, int]:
        """Sends handed to each technology, and the messages the relays piggybacked towards each."""
        sent: dict[str, int] = {}
        for technology in self.technologies.values():
            sent |= technology.sent
        return sent | {name: queues.forwarded for name, queues in self.relays.items()}

    def waiting_pairs(self) -> np.ndarray:
        """(receiver, message) pairs received since the last drain, by path: at the end, never handed over."""
        waiting = np.zeros(len(Route), dtype=np.int64)
        for technology in self.technologies.values():
            arrivals = technology.waiting()
            if any(a.payloads for a in arrivals):
                relayed = self._pairs(arrivals)[3]
                paths = np.where(relayed, Route.RELAYED, technology.route)
                waiting += np.bincount(paths, minlength=len(Route))
        return waiting

    def metrics(self, outcomes: CommMetrics) -> dict[str, object]:
        """Radio-level counters: sends, each technology's metrics (frames, outcomes, channel busy ratio, LTE
        latency and outcomes), and the accounting of every message (`cosim.accounting`)."""
        from cosim.accounting import accounting

        return {"sent": dict(self.sent),
                **{TECHNOLOGIES[name].metrics_key: t.metrics() for name, t in self.technologies.items()},
                "accounting": accounting(self, outcomes)}
