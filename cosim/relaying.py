"""The dual-radio relay (Table I, scenario 3: C -> BS -> relay -> BS -> B -> A), one direction at a time.

A type-3 vehicle queues, for one technology, the fresh messages it received on the other from senders
it does not hear on this one itself (`cosim.radio_channel` decides which), and piggybacks them in its
next frame on this technology. A queue keeps one message per sender (the newest), drops at the send
those older than the freshness window and those beyond the cap, and empties at every send.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cosim.awareness import MESSAGE, Frames
from cosim.codec import encode

#: sender slot -> (timestamp, the message row the relay keeps)
Queue = dict[int, tuple[int, np.void]]


@dataclass
class RelayQueueCounts:
    """What became of the messages a relay queued for its other technology (but those it forwarded)."""

    queued: int = 0
    superseded: int = 0  # a newer message of the same sender took its place in the queue
    stale: int = 0  # older than the freshness window at the relay's next send
    over_cap: int = 0  # beyond `relay_max_messages` at that send
    relay_left: int = 0  # the relay left the road with the message queued


@dataclass(frozen=True)
class Piggyback:
    """What a relay's next frame on one technology carries besides its own message: the frame's bytes
    (None: every queued message was stale), the senders and timestamps of the messages it forwards,
    and how many queued ones it drops as stale or over the cap."""

    payload: bytes | None
    senders: np.ndarray
    timestamps: np.ndarray
    stale: int
    over_cap: int


class RelayQueues:
    """The relays' queues towards one technology, by relay slot."""

    def __init__(self, freshness_ns: int, max_messages: int) -> None:
        self.freshness_ns = freshness_ns
        self.max_messages = max_messages
        self.queues: dict[int, Queue] = {}
        self.counts = RelayQueueCounts()
        self.forwarded = 0  # messages piggybacked

    def open(self, slot: int) -> None:
        """A new relay: an empty queue."""
        self.queues[slot] = {}

    def close(self, slot: int) -> None:
        """The relay left the road: what it had queued is lost."""
        queue = self.queues.pop(slot, None)
        if queue:
            self.counts.relay_left += len(queue)

    def put(self, relay: np.ndarray, sender: np.ndarray, timestamp_ns: np.ndarray, rows: np.ndarray) -> None:
        """Queue message `rows[i]` of `sender[i]` at `relay[i]`, in order (a later one of the same sender
        supersedes an earlier one)."""
        relays = np.unique(relay).tolist()
        before = sum(len(self.queues[r]) for r in relays)
        for k, r, s, t in zip(range(rows.size), relay.tolist(), sender.tolist(), timestamp_ns.tolist(),
                              strict=True):
            self.queues[r][s] = (t, rows[k])
        self.counts.queued += rows.size
        self.counts.superseded += rows.size - (sum(len(self.queues[r]) for r in relays) - before)

    def piggybacks(self, messages: Frames, slots: np.ndarray, send_ns: np.ndarray,
                   relays: np.ndarray) -> dict[int, Piggyback]:
        """What the frames of the relays among `messages` (rows `relays`, ascending; row k is slot
        `slots[k]`'s own message, sent at `send_ns[k]`) carry: each queue as it stands now (queues change
        only when the channel is drained, at the next update, after every send of this one), fresh at the
        send instant and capped; all the frames encoded at once."""
        chosen: dict[int, tuple[list[tuple[int, int, np.void]], int, int]] = {}
        for k in relays.tolist():
            queue = self.queues[int(slots[k])]
            if not queue:
                continue
            oldest = int(send_ns[k]) - self.freshness_ns
            fresh = [(sender, ts, row) for sender, (ts, row) in queue.items() if ts >= oldest]
            chosen[k] = fresh[: self.max_messages], len(queue) - len(fresh), max(0, len(fresh) - self.max_messages)
        carrying = [k for k, (fresh, _, _) in chosen.items() if fresh]
        payloads: dict[int, bytes] = {}
        if carrying:
            counts = np.array([len(chosen[k][0]) for k in carrying], dtype=np.int64)
            relayed = np.fromiter((row for k in carrying for _, _, row in chosen[k][0]), dtype=MESSAGE,
                                  count=int(counts.sum()))
            frames = encode(messages.relaying(np.array(carrying), relayed, counts))
            payloads = dict(zip(carrying, frames, strict=True))
        return {k: Piggyback(payloads.get(k), np.array([s for s, _, _ in fresh], dtype=np.int64),
                             np.array([ts for _, ts, _ in fresh], dtype=np.int64), stale, over_cap)
                for k, (fresh, stale, over_cap) in chosen.items()}

    def forward(self, slot: int, frame: bytes, piggyback: Piggyback | None, forwarded_ns: np.ndarray) -> bytes:
        """The relay's frame (`frame` if it had nothing queued); its queue empties, and the newest
        timestamp it forwarded per sender (`forwarded_ns`, its row) is noted: a message is forwarded once."""
        if piggyback is None:
            return frame
        self.queues[slot].clear()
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
        return sum(len(q) for q in self.queues.values())
