"""The edge relay server: latest awareness message per vehicle, indexed by square tiles, with a TTL.

Vehicles push their latest message (stored under the tile of the position it was sent from; a newer
message of the same vehicle replaces the older one, wherever it was) and pull every fresh message of
their own and the neighbouring tiles except their own (Algorithm 1's PushMessageToCloud and
PullCellularVehicle). Fresh means generated (pushed) at most `ttl_s` ago. During an outage the server
answers nothing ("server down"); it restarts empty, so nothing stored before an outage is served
afterwards as if fresh.

Defaults (assumptions where no standard applies): 250 m tiles and one ring of neighbours (the
issue); 1 s TTL (the issue; ETSI EN 302 637-2 keeps CAM information valid for about 1 s at most);
a 16-byte pull request (requester id, tile, sequence number), an 8-byte response header and an
8-byte header per carried message (sender id and generation time), sized like a compact binary
(not JSON) protocol.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from radios.config import check_int, check_positive
from radios.outages import Outages, outage_intervals_ns
from radios.outcomes import Outcome
from radios.units import s_to_ns

Tile = tuple[int, int]


class StoredMessage(NamedTuple):
    """A vehicle's latest message as the server keeps and serves it."""

    sender: int
    push_ns: int
    server_ns: int
    payload: bytes


@dataclass(frozen=True)
class RelayConfig:
    """Tiling, freshness, protocol sizes and fault injection of the relay server."""

    tile_m: float = 250.0
    neighbour_rings: int = 1
    ttl_s: float = 1.0
    request_bytes: int = 16
    response_header_bytes: int = 8
    message_header_bytes: int = 8
    outages_s: tuple[tuple[float, float], ...] = ()

    def __post_init__(self) -> None:
        check_positive("tile_m", self.tile_m)
        check_int("neighbour_rings", self.neighbour_rings, 0)
        check_positive("ttl_s", self.ttl_s)
        check_int("request_bytes", self.request_bytes, 1)
        check_int("response_header_bytes", self.response_header_bytes, 0)
        check_int("message_header_bytes", self.message_header_bytes, 0)
        outage_intervals_ns("outages_s", self.outages_s)


class RelayServer:
    """Push/pull store by tile; pure bookkeeping, no timing of its own (the access network adds it)."""

    def __init__(self, config: RelayConfig | None = None) -> None:
        self.config = config or RelayConfig()
        self._ttl_ns = s_to_ns(self.config.ttl_s)
        self._outages = Outages(outage_intervals_ns("outages_s", self.config.outages_s))
        rings = range(-self.config.neighbour_rings, self.config.neighbour_rings + 1)
        self._offsets = [(dx, dy) for dx in rings for dy in rings]
        self._tiles: dict[Tile, dict[int, StoredMessage]] = {}
        self._tile_of_sender: dict[int, Tile] = {}
        self._restarted_at = -1
        self._next_purge_ns = self._ttl_ns

    def tile_of(self, x_m: float, y_m: float) -> Tile:
        """The tile a position falls in."""
        return math.floor(x_m / self.config.tile_m), math.floor(y_m / self.config.tile_m)

    def add_outage(self, start_ns: int, end_ns: int) -> None:
        """Take the server down for [start_ns, end_ns)."""
        self._outages.add(start_ns, end_ns)

    def down_at(self, t_ns: int) -> bool:
        """True while the server is down."""
        return bool(self._outages) and self._outages.down_at(t_ns)

    def store(self, sender: int, tile: Tile, push_ns: int, now_ns: int, payload: bytes) -> Outcome:
        """Keep `payload` as `sender`'s latest message: DELIVERED, SUPERSEDED (older) or SERVER_DOWN."""
        if not self._up(now_ns):
            return Outcome.SERVER_DOWN
        old_tile = self._tile_of_sender.get(sender)
        if old_tile is not None:
            old = self._tiles[old_tile][sender]
            if old.push_ns > push_ns:
                return Outcome.SUPERSEDED
            if old_tile != tile:
                del self._tiles[old_tile][sender]
        entries = self._tiles.get(tile)
        if entries is None:
            entries = self._tiles[tile] = {}
        entries[sender] = StoredMessage(sender, push_ns, now_ns, payload)
        self._tile_of_sender[sender] = tile
        return Outcome.DELIVERED

    def serve(self, requester: int, tile: Tile, now_ns: int) -> list[StoredMessage] | None:
        """Every fresh message of `tile` and its neighbours except the requester's (None: server down)."""
        if not self._up(now_ns):
            return None
        horizon = now_ns - self._ttl_ns
        tiles = self._tiles
        tx, ty = tile
        found: list[StoredMessage] = []
        for dx, dy in self._offsets:
            entries = tiles.get((tx + dx, ty + dy))
            if entries:
                found.extend([m for m in entries.values() if m.push_ns >= horizon and m.sender != requester])
        return found

    def response_bytes(self, messages: list[StoredMessage]) -> int:
        """Application bytes of a pull response carrying `messages`."""
        header = self.config.message_header_bytes
        return (self.config.response_header_bytes
                + sum([len(m.payload) for m in messages]) + header * len(messages))

    def _up(self, now_ns: int) -> bool:
        """False while down; on the first access after an outage, forget everything (restart)."""
        if self._outages:
            if self._outages.down_at(now_ns):
                return False
            start = self._outages.last_start_at_or_before(now_ns)
            if start is not None and start > self._restarted_at:
                self._tiles.clear()
                self._tile_of_sender.clear()
                self._restarted_at = start
        if now_ns >= self._next_purge_ns:
            self._purge(now_ns - self._ttl_ns)
            self._next_purge_ns = now_ns + self._ttl_ns
        return True

    def _purge(self, horizon_ns: int) -> None:
        """Drop entries generated before `horizon_ns` (they can never be served again)."""
        for tile, entries in list(self._tiles.items()):
            for sender in [s for s, m in entries.items() if m.push_ns < horizon_ns]:
                del entries[sender]
                del self._tile_of_sender[sender]
            if not entries:
                del self._tiles[tile]
