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

Speed: each tile caches an immutable snapshot of its entries (rebuilt only after a store into it),
with its payload bytes and oldest generation time, so a pull costs O(tiles), not O(messages): the
response keeps the snapshots and lists its messages only when it is delivered. Each pull area keeps
the list of its tiles that exist until a tile is made or deleted. Stale entries are
deleted as soon as a pull meets them (they can never become fresh again) and by a sweep every TTL.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from itertools import chain
from operator import itemgetter
from typing import NamedTuple

from radios.config import check_choice, check_int, check_positive
from radios.outages import Outages, outage_intervals_ns
from radios.outcomes import Outcome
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


_push_ns = itemgetter(1)  # StoredMessage.push_ns, for C-level min()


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
    """A pull's answer: the requested tiles' snapshots at serve time, minus the requester's message."""

    __slots__ = ("_mine", "_parts", "count", "size_bytes")

    def __init__(self, parts: list[tuple[StoredMessage, ...]], mine: StoredMessage | None, count: int,
                 size_bytes: int) -> None:
        self._parts = parts
        self._mine = mine  # the requester's own message if one of the parts holds it
        self.count = count
        self.size_bytes = size_bytes

    def messages(self) -> list[StoredMessage]:
        """The carried messages (every fresh one of the area but the requester's)."""
        out = list(chain.from_iterable(self._parts))
        if self._mine is not None:
            out.remove(self._mine)  # a sender has one message in the whole store: this one
        return out


class _Tile:
    """One tile's entries (sender -> latest message) and its cached snapshot."""

    __slots__ = ("entries", "oldest_push_ns", "payload_bytes", "snapshot")

    def __init__(self) -> None:
        self.entries: dict[int, StoredMessage] = {}
        self.payload_bytes = 0
        self.snapshot: tuple[StoredMessage, ...] | None = None
        self.oldest_push_ns = 0

    def put(self, message: StoredMessage) -> None:
        old = self.entries.get(message.sender)
        if old is not None:
            self.payload_bytes -= len(old.payload)
        self.entries[message.sender] = message
        self.payload_bytes += len(message.payload)
        self.snapshot = None

    def take(self, sender: int) -> None:
        self.payload_bytes -= len(self.entries.pop(sender).payload)
        self.snapshot = None

    def view(self, horizon_ns: int, forget: Callable[[int], None]) -> tuple[StoredMessage, ...]:
        """The fresh entries (generated at or after `horizon_ns`); stale ones are deleted."""
        if self.snapshot is None or self.oldest_push_ns < horizon_ns:
            # every entry, not only the old snapshot's: a store since then must not shield stale ones
            for m in [m for m in self.entries.values() if m.push_ns < horizon_ns]:
                self.take(m.sender)
                forget(m.sender)
            self.snapshot = tuple(self.entries.values())
            self.oldest_push_ns = min(map(_push_ns, self.snapshot), default=horizon_ns)
        return self.snapshot


class RelayServer:
    """Push/pull store by tile; pure bookkeeping, no timing of its own (the access network adds it)."""

    def __init__(self, config: RelayConfig | None = None) -> None:
        self.config = config or RelayConfig()
        self._ttl_ns = s_to_ns(self.config.ttl_s)
        self._outages = Outages(outage_intervals_ns("outages_s", self.config.outages_s))
        self._rings = self.config.neighbour_rings
        self._response_header_bytes = self.config.response_header_bytes
        self._message_header_bytes = self.config.message_header_bytes
        rings = range(-self._rings, self._rings + 1)
        self._offsets = [(dx, dy) for dx in rings for dy in rings]
        self._tiles: dict[Tile, _Tile] = {}
        self._layout = 0  # counts the tiles made and deleted: the areas below hold while it stays
        self._areas: dict[Tile, tuple[int, list[_Tile]]] = {}  # a tile -> its pull area's tiles in use
        self._latest: dict[int, tuple[Tile, StoredMessage]] = {}
        self._restarted_at = -1
        self._next_sweep_ns = self._ttl_ns

    def tile_of(self, x_m: float, y_m: float) -> Tile:
        """The tile a position falls in."""
        return math.floor(x_m / self.config.tile_m), math.floor(y_m / self.config.tile_m)

    def add_outage(self, start_ns: int, end_ns: int) -> None:
        """Take the server down for [start_ns, end_ns)."""
        self._outages.add(start_ns, end_ns)

    def down_at(self, t_ns: int) -> bool:
        """True while the server is down."""
        return bool(self._outages) and self._outages.down_at(t_ns)

    def store(self, sender: int, tile: Tile, push_ns: int, now_ns: int, payload: bytes,
              relayed_by: int = -1) -> Outcome:
        """Keep `payload` as `sender`'s latest message: DELIVERED, SUPERSEDED (older; for a copy a relay
        pushed, `relayed_by`, also the same message again) or SERVER_DOWN."""
        if (self._outages.any or now_ns >= self._next_sweep_ns) and not self._up(now_ns):
            return Outcome.SERVER_DOWN
        latest = self._latest.get(sender)
        if latest is not None:
            old_tile, old = latest
            if old.push_ns > push_ns or (relayed_by >= 0 and old.push_ns == push_ns):
                return Outcome.SUPERSEDED
            if old_tile != tile:
                self._tiles[old_tile].take(sender)
        place = self._tiles.get(tile)
        if place is None:
            place = self._tiles[tile] = _Tile()
            self._layout += 1
        message = StoredMessage(sender, push_ns, now_ns, payload, relayed_by)
        place.put(message)
        self._latest[sender] = (tile, message)
        return Outcome.DELIVERED

    def serve(self, requester: int, tile: Tile, now_ns: int) -> PullResponse | None:
        """Every fresh message of `tile` and its neighbours except the requester's (None: server down)."""
        if (self._outages.any or now_ns >= self._next_sweep_ns) and not self._up(now_ns):
            return None
        horizon = now_ns - self._ttl_ns
        area = self._areas.get(tile)
        if area is None or area[0] != self._layout:
            tiles = self._tiles
            keys = [(tile[0] + dx, tile[1] + dy) for dx, dy in self._offsets]
            area = self._areas[tile] = (self._layout, [tiles[key] for key in keys if key in tiles])
        parts = []
        count = payload = 0
        for place in area[1]:
            if place.entries:
                part = place.snapshot
                if part is None or place.oldest_push_ns < horizon:  # as place.view(), which is valid
                    part = place.view(horizon, self._latest.__delitem__)
                parts.append(part)
                count += len(part)
                payload += place.payload_bytes
        latest = self._latest.get(requester)
        mine = None
        if latest is not None:
            (mx, my), message = latest
            if abs(mx - tile[0]) <= self._rings and abs(my - tile[1]) <= self._rings:
                mine = message
                count -= 1
                payload -= len(message.payload)
        size = self._response_header_bytes + payload + self._message_header_bytes * count
        return PullResponse(parts, mine, count, size)

    def _up(self, now_ns: int) -> bool:
        """False while down; on the first access after an outage, forget everything (restart). Also
        sweeps once a TTL; store() and serve() skip the call when there is nothing to do."""
        if self._outages.any:
            if self._outages.down_at(now_ns):
                return False
            start = self._outages.last_start_at_or_before(now_ns)
            if start is not None and start > self._restarted_at:
                self._tiles.clear()
                self._layout += 1
                self._latest.clear()
                self._restarted_at = start
        if now_ns >= self._next_sweep_ns:
            self._sweep(now_ns - self._ttl_ns)
            self._next_sweep_ns = now_ns + self._ttl_ns
        return True

    def _sweep(self, horizon_ns: int) -> None:
        """Drop entries generated before `horizon_ns` everywhere (they can never be served again)."""
        for key, place in list(self._tiles.items()):
            for sender in [s for s, m in place.entries.items() if m.push_ns < horizon_ns]:
                place.take(sender)
                del self._latest[sender]
            if not place.entries:
                del self._tiles[key]
                self._layout += 1
