"""The dual-radio relay (Table I, scenario 3: C -> BS -> relay -> BS -> B -> A), one direction at a time.

A type-3 vehicle queues, for one technology, the fresh messages it received on the other from senders
it does not hear on this one itself (`cosim.radio_channel` decides which), and piggybacks them in its
next frame on this technology. A queue keeps one message per sender (the newest), drops at the send
those older than the freshness window and those beyond the cap (`relay_max_messages`, or fewer where the
frame would pass its technology's largest payload: an 802.11p MSDU is at most 2304 octets, IEEE
802.11-2016 9.2.4.7, and a relay's own message with a `qtable` Q-table may fill most of it), and empties at
every send. A frame
carries its messages in the order their senders entered the queue since the relay's last send.

The queues are dense (relay slot x sender slot) arrays, so queueing and choosing what every relay of an
update carries are a few array operations, whatever the number of messages.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cosim.awareness import MESSAGE, Frames, put_rows, take_rows
from cosim.codec import encode, piggyback_room

EMPTY = np.iinfo(np.int64).min  # no message of that sender queued at that relay
_LAST = np.iinfo(np.int64).max  # sorts after every queueing order


@dataclass
class RelayQueueCounts:
    """What became of the messages a relay queued for its other technology (but those it forwarded)."""

    queued: int = 0
    superseded: int = 0  # a newer message of the same sender took its place in the queue
    stale: int = 0  # older than the freshness window at the relay's next send
    over_cap: int = 0  # beyond `relay_max_messages`, or what fits in the frame, at that send
    relay_left: int = 0  # the relay left the road with the message queued


@dataclass(frozen=True)
class Piggyback:
    """What a relay's next frame on one technology carries besides its own message: the frame's bytes
    (None: no queued message was fresh, or none fitted), the senders and timestamps of the messages it forwards,
    and how many queued ones it drops as stale or over the cap."""

    payload: bytes | None
    senders: np.ndarray
    timestamps: np.ndarray
    stale: int
    over_cap: int


class RelayQueues:
    """The relays' queues towards one technology: per (relay slot, sender slot) the timestamp and row of
    the newest message queued (`EMPTY`: none) and when its sender entered the queue."""

    def __init__(self, freshness_ns: int, max_messages: int, max_payload_bytes: int | None = None) -> None:
        self.freshness_ns = freshness_ns
        self.max_messages = max_messages
        self.max_payload_bytes = max_payload_bytes  # the technology's largest payload (None: no limit)
        self.timestamp_ns = np.full((0, 0), EMPTY, dtype=np.int64)
        self.entered = np.zeros((0, 0), dtype=np.int64)  # queueing order (a running count of messages queued)
        self.rows = np.zeros((0, 0), dtype=MESSAGE)
        self._latest = np.full((0, 0), -1, dtype=np.int64)  # scratch of `put`, back at -1 between calls
        self.counts = RelayQueueCounts()
        self.forwarded = 0  # messages piggybacked

    def grow(self, capacity: int) -> None:
        """Room for slots up to `capacity` (as relays and as senders)."""
        pad = ((0, capacity - self.timestamp_ns.shape[0]),) * 2
        self.timestamp_ns = np.pad(self.timestamp_ns, pad, constant_values=EMPTY)
        self.entered = np.pad(self.entered, pad)
        self.rows = np.pad(self.rows, pad)
        self._latest = np.pad(self._latest, pad, constant_values=-1)

    def open(self, slot: int) -> None:
        """A new relay: an empty queue."""
        self.timestamp_ns[slot] = EMPTY

    def close(self, slot: int) -> None:
        """The vehicle in `slot` left the road: what it had queued as a relay is lost."""
        self.counts.relay_left += int(np.count_nonzero(self.timestamp_ns[slot] != EMPTY))
        self.timestamp_ns[slot] = EMPTY

    def put(self, relay: np.ndarray, sender: np.ndarray, timestamp_ns: np.ndarray, rows: np.ndarray) -> None:
        """Queue message `rows[i]` of `sender[i]` at `relay[i]`, in order (a later one of the same sender
        supersedes an earlier one, keeping its place in the queue)."""
        n = rows.size
        at = np.arange(n)
        empty = self.timestamp_ns[relay, sender] == EMPTY  # before this batch
        entering = np.flatnonzero(empty)
        r, s = relay[entering], sender[entering]
        self.entered[r, s] = _LAST
        np.minimum.at(self.entered, (r, s), self.counts.queued + entering)  # each sender's first entry
        np.maximum.at(self._latest, (relay, sender), at)
        last = np.flatnonzero(self._latest[relay, sender] == at)  # each (relay, sender)'s last entry
        r, s = relay[last], sender[last]
        self._latest[r, s] = -1
        self.timestamp_ns[r, s] = timestamp_ns[last]
        put_rows(self.rows, (r, s), take_rows(rows, last))
        self.counts.queued += n
        self.counts.superseded += n - int(np.count_nonzero(empty[last]))

    def piggybacks(self, messages: Frames, slots: np.ndarray, send_ns: np.ndarray, own_bytes: np.ndarray,
                   relays: np.ndarray) -> dict[int, Piggyback]:
        """What the frames of the relays among `messages` (rows `relays`, ascending; row k is slot
        `slots[k]`'s own message, sent at `send_ns[k]`, its own frame `own_bytes[k]` long) carry: each
        queue as it stands now (queues change only when the channel is drained, at the next update, after
        every send of this one), fresh at the send instant and capped; all the frames encoded at once."""
        if relays.size == 0:
            return {}
        relay_slots = slots[relays]
        timestamp = self.timestamp_ns[relay_slots]
        queued = np.count_nonzero(timestamp != EMPTY, axis=1)
        fresh = (timestamp != EMPTY) & (timestamp >= (send_ns[relays] - self.freshness_ns)[:, None])
        n_fresh = np.count_nonzero(fresh, axis=1)
        carried = np.minimum(n_fresh, self.max_messages)
        if self.max_payload_bytes is not None:
            carried = np.minimum(carried, piggyback_room(own_bytes[relays], self.max_payload_bytes))
        in_order = np.argsort(np.where(fresh, self.entered[relay_slots], _LAST), axis=1, kind="stable")
        take = np.arange(timestamp.shape[1]) < carried[:, None]
        which, senders = take.nonzero()[0], in_order[take]
        carrying = carried > 0
        payloads: list[bytes | None] = [None] * relays.size
        if carrying.any():
            relayed = take_rows(self.rows, (relay_slots[which], senders))
            frames = encode(messages.relaying(relays[carrying], relayed, carried[carrying]))
            for i, frame in zip(np.flatnonzero(carrying).tolist(), frames, strict=True):
                payloads[i] = frame
        ends = np.cumsum(carried)
        timestamps = timestamp[which, senders]
        return {k: Piggyback(payloads[i], senders[end - n:end], timestamps[end - n:end], stale, over_cap)
                for i, (k, n, end, stale, over_cap) in enumerate(zip(
                    relays.tolist(), carried.tolist(), ends.tolist(), (queued - n_fresh).tolist(),
                    (n_fresh - carried).tolist(), strict=True))
                if queued[i]}

    def forward(self, slot: int, frame: bytes, piggyback: Piggyback, forwarded_ns: np.ndarray) -> bytes:
        """The frame of relay `slot`, whose own frame is `frame`, with what it had queued (`piggyback`); its
        queue empties, and the newest timestamp it forwarded per sender (`forwarded_ns`, its row) is noted:
        a message is forwarded once."""
        self.timestamp_ns[slot] = EMPTY
        self.counts.stale += piggyback.stale
        self.counts.over_cap += piggyback.over_cap
        if piggyback.payload is None:
            return frame
        senders = piggyback.senders
        forwarded_ns[senders] = np.maximum(forwarded_ns[senders], piggyback.timestamps)
        self.forwarded += senders.size
        return piggyback.payload

    def pending(self) -> int:
        """Messages still queued (at the end of a run: never forwarded)."""
        return int(np.count_nonzero(self.timestamp_ns != EMPTY))
