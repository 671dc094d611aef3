"""The edge relay server: latest awareness message per vehicle, indexed by square tiles, with a TTL.

Vehicles push their latest message (stored under the tile of the position it was sent from; a newer
message of the same vehicle replaces the older one, wherever it was) and pull every fresh message of
their own and the neighbouring tiles except their own (Algorithm 1's PushMessageToCloud and
PullCellularVehicle). A push may also carry messages a relay pushes on behalf of their senders (Table I,
scenario 3); each is stored as its sender's, under the tile of the position it reports, unless the
server holds that message or a newer one of the sender already, so one copy is served however many
relays pushed it. Fresh means generated (pushed) at most `ttl_s` ago. During an outage the server
answers nothing ("server down"); it restarts empty, so nothing stored before an outage is served
afterwards as if fresh.

Defaults (assumptions where no standard applies): 250 m tiles and one ring of neighbours, so a pull
covers at least one tile (250 m) around the puller in every direction; 1 s TTL (ETSI EN 302 637-2
keeps CAM information valid for about 1 s at most); a 16-byte pull request (requester id, tile,
sequence number), an 8-byte response header and an 8-byte header per carried message (sender id and
generation time), sized like a compact binary (not JSON) protocol.

Speed: the store is one row of numbers per sender (`radios.relay.entries`: tile, times, size, its
place in its tile) with the payloads in a list beside it, so a pull is one pass over the rows of the senders
in the puller's area, and a response carries those rows and the payloads' references, not a tuple per
message. Stale entries are deleted as soon as a pull meets them (they can never become fresh again) and by
a sweep every TTL.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from radios.config import check_choice, check_int, check_positive
from radios.outages import Outages, outage_intervals_ns
from radios.outcomes import Outcome
from radios.relay import entries
from radios.units import s_to_ns

Tile = tuple[int, int]


class StoredMessage(NamedTuple):
    """A vehicle's latest message as the server keeps and serves it (`relayed_by`: the vehicle that pushed
    it on the sender's behalf; -1: the sender itself)."""

    sender: int
    push_ns: int
    server_ns: int
    payload: bytes
    relayed_by: int = -1


_OUTCOMES = tuple(Outcome)  # by code, as the store functions return them


@dataclass(frozen=True)
class RelayConfig:
    """Tiling, freshness, protocol sizes and fault injection of the relay server; `record_deliveries=False`
    keeps of the per-message delivery table only each row's age and the messages that reached someone
    (`radios.relay.deliveries`)."""

    tile_m: float = 250.0
    neighbour_rings: int = 1
    ttl_s: float = 1.0
    request_bytes: int = 16
    response_header_bytes: int = 8
    message_header_bytes: int = 8
    outages_s: tuple[tuple[float, float], ...] = ()
    record_deliveries: bool = True

    def __post_init__(self) -> None:
        check_positive("tile_m", self.tile_m)
        check_int("neighbour_rings", self.neighbour_rings, 0)
        check_positive("ttl_s", self.ttl_s)
        check_int("request_bytes", self.request_bytes, 1)
        check_int("response_header_bytes", self.response_header_bytes, 0)
        check_int("message_header_bytes", self.message_header_bytes, 0)
        outage_intervals_ns("outages_s", self.outages_s)
        check_choice("record_deliveries", self.record_deliveries, (False, True))


class PullResponse:
    """A pull's answer: the served messages' rows (`radios.relay.entries` served columns) and payloads,
    every fresh one of the area but the requester's, as they were at serve time."""

    __slots__ = ("count", "payloads", "rows", "size_bytes")

    def __init__(self, rows: np.ndarray, payloads: list[bytes], size_bytes: int) -> None:
        self.rows = rows
        self.payloads = payloads
        self.count = len(payloads)
        self.size_bytes = size_bytes

    def messages(self) -> list[StoredMessage]:
        """The carried messages, one `StoredMessage` each (for reports and tests)."""
        return [StoredMessage(sender, push_ns, server_ns, payload, relayed_by) for (sender, push_ns, server_ns,
                relayed_by), payload in zip(self.rows.tolist(), self.payloads, strict=True)]


class RelayServer:
    """Push/pull store by tile; pure bookkeeping, no timing of its own (the access network adds it)."""

    def __init__(self, config: RelayConfig | None = None) -> None:
        self.config = config or RelayConfig()
        self._ttl_ns = s_to_ns(self.config.ttl_s)
        self._outages = Outages(outage_intervals_ns("outages_s", self.config.outages_s))
        self._rings = self.config.neighbour_rings
        self._response_header_bytes = self.config.response_header_bytes
        self._message_header_bytes = self.config.message_header_bytes
        self._rows = np.zeros((0, entries.WIDTH), dtype=np.int64)  # a sender's row: its latest message
        self._payloads: list[bytes | None] = []  # by row
        self._slots: dict[int, int] = {}  # sender -> its row, while it may hold a message
        self._free: list[int] = []  # rows of no sender
        self._keys = np.empty(0, dtype=np.int64)  # serve_area's scratch, one per row
        self._stores = 0  # stores so far: a message's place in the tile it comes into
        self._restarted_at = -1
        self._next_sweep_ns = self._ttl_ns

    def tile_of(self, x_m: float, y_m: float) -> Tile:
        """The tile a position falls in."""
        return math.floor(x_m / self.config.tile_m), math.floor(y_m / self.config.tile_m)

    def tiles_of(self, x_m: np.ndarray, y_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The tiles (x, y indices) positions fall in, as `tile_of` for each."""
        tile_m = self.config.tile_m
        return np.floor(x_m / tile_m).astype(np.int64), np.floor(y_m / tile_m).astype(np.int64)

    def add_outage(self, start_ns: int, end_ns: int) -> None:
        """Take the server down for [start_ns, end_ns)."""
        self._outages.add(start_ns, end_ns)

    def down_at(self, t_ns: int) -> bool:
        """True while the server is down."""
        return bool(self._outages) and self._outages.down_at(t_ns)

    def _slot(self, sender: int) -> int:
        """The row of `sender` (a free one, or a new one, if it has none): rows follow the senders that may
        hold a message, not every sender there was."""
        slot = self._slots.get(sender)
        if slot is None:
            if not self._free:
                size = len(self._payloads)
                grow = max(16, size)
                self._rows = np.concatenate([self._rows, np.zeros((grow, entries.WIDTH), dtype=np.int64)])
                self._keys = np.empty(len(self._rows), dtype=np.int64)
                self._payloads.extend([None] * grow)
                self._free.extend(range(size + grow - 1, size - 1, -1))
            slot = self._slots[sender] = self._free.pop()
        return slot

    def store(self, sender: int, tile: Tile, push_ns: int, now_ns: int, payload: bytes,
              relayed_by: int = -1) -> Outcome:
        """Keep `payload` as `sender`'s latest message: DELIVERED, SUPERSEDED (older; for a copy a relay
        pushed, `relayed_by`, also the same message again) or SERVER_DOWN."""
        if (self._outages.any or now_ns >= self._next_sweep_ns) and not self._up(now_ns):
            return Outcome.SERVER_DOWN
        slot = self._slot(sender)
        self._stores += 1
        outcome = entries.store_one(self._rows, slot, sender, tile[0], tile[1], push_ns, now_ns, len(payload),
                                    relayed_by, self._stores)
        if outcome == Outcome.DELIVERED:
            self._payloads[slot] = payload
        return _OUTCOMES[outcome]

    def store_copies(self, senders: np.ndarray, x_m: np.ndarray, y_m: np.ndarray, push_ns: np.ndarray,
                     now_ns: int, payloads: list[bytes], relayed_by: int) -> np.ndarray:
        """`store` of each message a relay pushed on behalf of its sender, in turn, each under the tile of the
        position it reports; their outcomes (as `Outcome` codes)."""
        if (self._outages.any or now_ns >= self._next_sweep_ns) and not self._up(now_ns):
            return np.full(len(payloads), int(Outcome.SERVER_DOWN), dtype=np.int64)
        slots = np.fromiter(map(self._slot, senders.tolist()), dtype=np.int64, count=len(payloads))
        tile_x, tile_y = self.tiles_of(x_m, y_m)
        sizes = np.fromiter(map(len, payloads), dtype=np.int64, count=len(payloads))
        outcomes = entries.store_many(self._rows, slots, senders, tile_x, tile_y, push_ns, now_ns, sizes, relayed_by,
                                      self._stores + 1)
        self._stores += len(payloads)
        for i in np.flatnonzero(outcomes == Outcome.DELIVERED).tolist():
            self._payloads[slots[i]] = payloads[i]
        return outcomes

    def serve(self, requester: int, tile: Tile, now_ns: int) -> PullResponse | None:
        """Every fresh message of `tile` and its neighbours except the requester's (None: server down)."""
        if (self._outages.any or now_ns >= self._next_sweep_ns) and not self._up(now_ns):
            return None
        rows, payload = entries.serve_area(self._rows, requester, tile[0], tile[1], self._rings,
                                           now_ns - self._ttl_ns, self._keys)
        slots = self._slots
        payloads = [self._payloads[slots[sender]] for sender in rows[:, entries.SENDER].tolist()]
        size = self._response_header_bytes + int(payload) + self._message_header_bytes * len(payloads)
        return PullResponse(rows, payloads, size)

    def _up(self, now_ns: int) -> bool:
        """False while down; on the first access after an outage, forget everything (restart). Also
        sweeps once a TTL; store() and serve() skip the call when there is nothing to do."""
        if self._outages.any:
            if self._outages.down_at(now_ns):
                return False
            start = self._outages.last_start_at_or_before(now_ns)
            if start is not None and start > self._restarted_at:
                self._rows[:, entries.STORED] = 0
                self._restarted_at = start
        if now_ns >= self._next_sweep_ns:
            self._sweep(now_ns - self._ttl_ns)
            self._next_sweep_ns = now_ns + self._ttl_ns
        return True

    def _sweep(self, horizon_ns: int) -> None:
        """Drop entries generated before `horizon_ns` everywhere (they can never be served again), and free the
        row of every sender that holds none."""
        rows = self._rows
        rows[rows[:, entries.PUSH_NS] < horizon_ns, entries.STORED] = 0
        for sender, slot in list(self._slots.items()):
            if not rows[slot, entries.STORED]:
                del self._slots[sender]
                self._payloads[slot] = None
                self._free.append(slot)
