"""Awareness messages over the modelled radios: IEEE 802.11p broadcast (V2V) and LTE via the relay server (V2N).

Type 1 OBUs broadcast over 802.11p; type 2 push to the edge relay server and pull their area
from it; type 3 do both and relay between the two (Table I, scenario 3: C -> BS -> relay -> BS
-> B -> A): a type-3 vehicle piggybacks, in its next 802.11p broadcast, the fresh messages it
pulled over LTE from senders it does not hear directly over 802.11p, and, in its next push,
the fresh messages it heard over 802.11p from senders it does not hear over LTE. Piggybacked
messages keep their sender and timestamp, travel without Q-tables, are never piggybacked again,
and each (relay, message) is forwarded at most once. Every vehicle sends at its own fixed offset
within the SUMO step (drawn by the application), so beacons are not synchronised.

Accounting: the channel keeps a few counters (one increment per send, or per batch, never a record per
message) of what it loses on the way (a sender that left before its send time, relay queue entries
superseded, stale, over the cap or left behind by a relay that left) and of the (receiver, message)
pairs it hands to the application per path; `cosim.accounting` puts them beside the radios' records at
the end of the run.
"""

from __future__ import annotations

from collections.abc import Generator

import numpy as np
import simpy

from cosim.appconfig import CommConfig
from cosim.awareness import Frames
from cosim.channels import Deliveries, frame_pairs
from cosim.codec import decode, encode
from cosim.fleet import NodeSlots
from cosim.kinematics import Kinematics
from cosim.knowledge import Route
from cosim.metrics import CommMetrics
from cosim.obu import Obu, draw_obus
from cosim.relaying import Piggyback, RelayQueues
from cosim.seeding import component_rng, component_seed
from radios.ieee80211p.frames import AccessCategory, Frame
from radios.ieee80211p.medium import Medium
from radios.lte.network import LteNetwork
from radios.relay import PullDelivery, RelayServer, V2nRelay

# The OBU types are bit sets (DUAL = DSRC | CELLULAR), so "has this radio" is one AND.
_HAS_80211P, _HAS_LTE = int(Obu.DSRC), int(Obu.CELLULAR)
NEVER = -1


class RadioChannel:
    """Routes each learner's message over the radios of its OBU; `drain` returns what arrived."""

    ideal = False

    def __init__(self, env: simpy.Environment, config: CommConfig, seed: int, step_ns: int,
                 freshness_ns: int) -> None:
        self.env = env
        self.step_ns = step_ns
        self._offset_rng = component_rng(seed, "send-offsets")
        self.config = config
        self._obu_rng = component_rng(seed, "obu")
        self.medium = Medium(env, component_seed(seed, "ieee80211p"), config.ieee80211p)
        self.medium.on_delivery = self._on_frame
        self.lte = LteNetwork(env, config.lte, component_seed(seed, "lte"))
        self.v2n = V2nRelay(self.lte, RelayServer(config.relay_server))
        self.v2n.on_deliveries = self._on_pulls
        self._ac = AccessCategory[config.access_category]
        self._decoded: dict = {}  # the decode memo: one parse per distinct payload
        self._frames: list[tuple[bytes, np.ndarray, np.ndarray]] = []  # received since the last drain
        self._pulls: list[PullDelivery] = []
        self._freshness_ns = freshness_ns  # what a relay forwards: at most this old (the application's window)
        self._slots = NodeSlots()
        self.obu = np.zeros(0, dtype=np.int8)
        self.node = np.zeros(0, dtype=np.int64)
        self.offset_ns = np.zeros(0, dtype=np.int64)
        # Relay bookkeeping, dense over slots: when a relay last heard a sender directly, over LTE,
        # and the newest timestamp it forwarded for that sender.
        self._heard_80211p = np.zeros((0, 0), dtype=np.int64)
        self._heard_lte = np.zeros((0, 0), dtype=np.int64)
        self._forwarded = np.zeros((0, 0), dtype=np.int64)
        self.relays = {name: RelayQueues(freshness_ns, config.relay_max_messages)
                       for name in ("relayed_to_80211p", "relayed_to_lte")}
        self._sent = {"80211p": 0, "lte_push": 0, "lte_pull": 0}
        # Accounting (cosim.accounting): messages handed to the channel, those whose sender left before its
        # send time, the send times of the last batch (those after the end are pending), the relay queues'
        # fates, and the (receiver, message) pairs handed to the application, by path.
        self.generated = 0
        self.to_radios = 0
        self.sender_left = 0
        self.last_send_ns = np.zeros(0, dtype=np.int64)
        self.handed_over = np.zeros(len(Route), dtype=np.int64)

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
        self._heard_80211p = np.pad(self._heard_80211p, pad, constant_values=NEVER)
        self._heard_lte = np.pad(self._heard_lte, pad, constant_values=NEVER)
        self._forwarded = np.pad(self._forwarded, pad, constant_values=NEVER)

    def attach(self, slots: np.ndarray, node_ids: np.ndarray) -> None:
        """Each new learner gets an OBU drawn with the scenario's shares, and its radios."""
        self._ensure(int(slots.max()) + 1)
        obus = draw_obus(slots.size, self.config.obu_shares, self._obu_rng)
        self.obu[slots] = obus
        self.node[slots] = node_ids
        self._slots.add(node_ids, slots)
        self.offset_ns[slots] = self._offset_rng.integers(0, self.step_ns, slots.size)
        for table in (self._heard_80211p, self._heard_lte, self._forwarded):
            table[slots, :] = NEVER
            table[:, slots] = NEVER
        for slot, node, obu in zip(slots.tolist(), node_ids.tolist(), obus.tolist(), strict=True):
            if obu & _HAS_80211P:
                self.medium.add_radio(node)
            if obu & _HAS_LTE:
                self.lte.add_ue(node)
            if obu == Obu.DUAL:
                for queues in self.relays.values():
                    queues.open(slot)

    def detach(self, slots: np.ndarray) -> None:
        for slot in slots.tolist():
            node, obu = int(self.node[slot]), int(self.obu[slot])
            if obu & _HAS_80211P:
                self.medium.remove_radio(node)
            if obu & _HAS_LTE:
                self.lte.remove_ue(node)
            for queues in self.relays.values():
                queues.close(slot)
            self._slots.remove(self.node[[slot]])
            self.obu[slot] = 0
            self.node[slot] = -1

    def move(self, kin: Kinematics, rows: np.ndarray, slots: np.ndarray) -> None:
        """Push this step's positions to both radios (constant until the next step)."""
        obu = self.obu[slots]
        xy = kin.xy_m[rows]
        dsrc = (obu & _HAS_80211P).astype(bool)
        if dsrc.any():
            self.medium.set_positions(self.node[slots[dsrc]], xy[dsrc])
        cell = (obu & _HAS_LTE).astype(bool)
        if cell.any():
            self.lte.set_positions(self.node[slots[cell]], xy[cell])

    def send_offsets_ns(self, slots: np.ndarray) -> np.ndarray:
        """Each learner's fixed send offset, uniform within a SUMO step (its position is constant there)."""
        return self.offset_ns[slots]

    # --- sending ----------------------------------------------------------------------------------

    def exchange(self, now_ns: int, slots: np.ndarray, messages: Frames) -> None:
        """Send each learner's frame (one per slot) at its own timestamp (its offset within this step)."""
        payloads = encode(messages)
        send_ns = messages.rows["timestamp_ns"]
        self.generated += slots.size
        self.last_send_ns = send_ns
        relays = np.flatnonzero(self.obu[slots] == Obu.DUAL) if self.config.relay else np.zeros(0, np.int64)
        piggybacks = {name: queues.piggybacks(messages, slots, send_ns, relays) for name, queues in self.relays.items()}
        in_turn = np.argsort(send_ns, kind="stable")
        rows = in_turn.tolist()
        self.env.process(self._send_in_turn(slots[in_turn].tolist(), [payloads[i] for i in rows],
                                            send_ns[in_turn].tolist(), rows, piggybacks))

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
        if self.node[slot] < 0:  # left the road before its send time
            self.sender_left += 1
            return
        self.to_radios += 1
        node, obu = int(self.node[slot]), int(self.obu[slot])
        if obu & _HAS_80211P:
            payload = self._relayed(slot, frame, piggybacks, k, "relayed_to_80211p")
            self.medium.radio(node).send(payload, self._ac, replace_key="awareness")
            self._sent["80211p"] += 1
        if obu & _HAS_LTE:
            ue = self.lte.ue(node)
            self.v2n.push(ue, self._relayed(slot, frame, piggybacks, k, "relayed_to_lte"))
            self.v2n.pull(ue)
            self._sent["lte_push"] += 1
            self._sent["lte_pull"] += 1

    def _relayed(self, slot: int, frame: bytes, piggybacks: dict[str, dict[int, Piggyback]], k: int,
                 name: str) -> bytes:
        """Row `k`'s frame towards one technology, with what the relay (if it is one) forwards on it."""
        return self.relays[name].forward(slot, frame, piggybacks[name].get(k), self._forwarded[slot])

    # --- receiving --------------------------------------------------------------------------------

    def _on_frame(self, frame: Frame, receiver_ids: np.ndarray, rx_power_dbm: np.ndarray,
                  rx_end_ns: np.ndarray) -> None:
        self._frames.append((frame.payload, receiver_ids, rx_end_ns))

    def _on_pulls(self, deliveries: list[PullDelivery]) -> None:
        self._pulls.extend(deliveries)

    def drain(self) -> list[Deliveries]:
        """Everything received since the last update, 802.11p frames then LTE pulls (the relays queue
        what they will forward meanwhile).

        The application runs every t_u (Algorithm 1), so what arrived in between is used at the update
        after its arrival, never before: batching the hand-over changes no outcome and saves the
        per-frame overhead.
        """
        frames, self._frames = self._frames, []
        pulls, self._pulls = self._pulls, []
        out = []
        if frames:
            out.append(self._direct(frames))
        if any(d.messages for d in pulls):
            out.append(self._pulled(pulls))
        return out

    def _direct(self, frames: list[tuple[bytes, np.ndarray, np.ndarray]]) -> Deliveries:
        """The pairs of the 802.11p frames received: every receiver of a frame with each of its rows."""
        parsed = decode([f[0] for f in frames], self._decoded)
        sizes = parsed.sizes
        fanout = np.fromiter((f[1].size for f in frames), dtype=np.int64, count=len(frames))
        receiver, record = frame_pairs(fanout, sizes)
        # a frame's head is its sender's own message, the rest piggybacked: pairs by path, per frame
        self.handed_over[Route.DIRECT_80211P] += int(fanout.sum())
        self.handed_over[Route.RELAYED] += int((fanout * (sizes - 1)).sum())
        return self._hand_over(np.concatenate([f[1] for f in frames])[receiver], parsed, record,
                               np.concatenate([f[2] for f in frames])[receiver], Route.DIRECT_80211P,
                               heard=self._heard_80211p, other=self._heard_lte, queues=self.relays["relayed_to_lte"])

    def _pulled(self, pulls: list[PullDelivery]) -> Deliveries:
        """The pairs of the LTE pull responses delivered: each puller with every row it was served."""
        carried = [m.payload for d in pulls for m in d.messages]
        parsed = decode(carried, self._decoded)
        per_pull = np.fromiter((len(d.messages) for d in pulls), dtype=np.int64, count=len(pulls))
        records_per_pull = np.bincount(np.repeat(np.arange(len(pulls)), per_pull), weights=parsed.sizes,
                                       minlength=len(pulls)).astype(np.int64)
        receiver = np.repeat([d.receiver for d in pulls], records_per_pull)
        arrival = np.repeat([d.delivered_ns for d in pulls], records_per_pull)
        self.handed_over[Route.CELLULAR] += len(carried)  # one head per carried message, as above
        self.handed_over[Route.RELAYED] += parsed.rows.size - len(carried)
        return self._hand_over(receiver, parsed, np.arange(parsed.rows.size), arrival, Route.CELLULAR,
                               heard=self._heard_lte, other=self._heard_80211p,
                               queues=self.relays["relayed_to_80211p"])

    def _hand_over(self, receiver: np.ndarray, parsed: Frames, record: np.ndarray, arrival: np.ndarray,
                   path: Route, **relay: object) -> Deliveries:
        if self.config.relay:
            self._queue_for_relay(receiver, parsed, record, **relay)  # type: ignore[arg-type]
        paths = np.where(parsed.relayed, Route.RELAYED, path).astype(np.int8)
        return Deliveries(receiver, parsed, record, arrival, paths)

    def _queue_for_relay(self, receiver_ids: np.ndarray, parsed: Frames, record: np.ndarray, *,
                         heard: np.ndarray, other: np.ndarray, queues: RelayQueues) -> None:
        """Note who each dual-OBU receiver heard on this technology; queue for the other one the
        messages whose sender it does not hear there itself. Pair k: `receiver_ids[k]` got `record[k]`."""
        rec = parsed.rows
        relay = self._slots.slots_of(receiver_ids)
        dual = (relay >= 0) & ~parsed.relayed[record]
        dual[dual] = self.obu[relay[dual]] == Obu.DUAL
        if not dual.any():
            return
        relay, record = relay[dual], record[dual]
        senders = self._slots.slots_of(rec["sender_id"])
        known = senders[record] >= 0
        relay, record = relay[known], record[known]
        sender, ts = senders[record], rec["timestamp_ns"][record]
        np.maximum.at(heard, (relay, sender), ts)
        last_other = other[relay, sender]
        unheard = (last_other == NEVER) | (self.env.now - last_other > self._freshness_ns)
        forward = np.flatnonzero(unheard & (ts > self._forwarded[relay, sender]) & (sender != relay))
        if forward.size == 0:
            return
        # copies of the rows: the relay keeps them, not the received frame
        queues.put(relay[forward], sender[forward], ts[forward], rec[record[forward]])

    # --- metrics ----------------------------------------------------------------------------------

    @property
    def sent(self) -> dict[str, int]:
        """Frames handed to each radio, and the messages the relays piggybacked towards each."""
        return {**self._sent, **{name: queues.forwarded for name, queues in self.relays.items()}}

    def waiting_pairs(self) -> np.ndarray:
        """(receiver, message) pairs received since the last drain, by path: at the end, never handed over."""
        waiting = np.zeros(len(Route), dtype=np.int64)
        if self._frames:
            parsed = decode([f[0] for f in self._frames], self._decoded)
            fanout = np.array([f[1].size for f in self._frames], dtype=np.int64)
            paths = np.where(parsed.relayed, Route.RELAYED, Route.DIRECT_80211P)
            pairs = np.repeat(fanout, parsed.sizes)
            waiting += np.bincount(paths, weights=pairs, minlength=len(Route)).astype(np.int64)
        carried = [m.payload for d in self._pulls for m in d.messages]
        if carried:
            parsed = decode(carried, self._decoded)
            waiting += np.bincount(np.where(parsed.relayed, Route.RELAYED, Route.CELLULAR), minlength=len(Route))
        return waiting

    def metrics(self, outcomes: CommMetrics) -> dict[str, object]:
        """Radio-level counters: frames, outcomes, channel busy ratio, LTE latency and outcomes, and the
        accounting of every message (`cosim.accounting`)."""
        from cosim.accounting import accounting
        from cosim.radio_metrics import radio_metrics

        return {"sent": dict(self.sent), **radio_metrics(self.medium, self.v2n),
                "accounting": accounting(self, outcomes)}

