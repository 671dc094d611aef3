"""The relay server's store as one row per sender: its latest message's tile, times and size.

`RelayServer` (`radios.relay.server`) keeps a vehicle's latest message in one row (its slot) of an int64
table (columns below); the payload bytes stay beside it in a list, so these functions see only numbers. A
store replaces the sender's row unless it holds the same message or a newer one; a pull is a pass over
the rows: the stored ones in the puller's tile or a neighbour, the stale ones deleted, the fresh ones
served in the order the server has always listed them (tile by tile of the area, then in the order each
message came into its tile). Plain loops, compiled with numba (`NUMBA_DISABLE_JIT=1` runs them as Python).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from radios.outcomes import Outcome

#: The columns of a sender's row: whether it holds a message, the sender, that message's tile, its push
#: (generation) and server instants, the relay that pushed it (-1: the sender itself), its place in its tile
#: and its bytes.
STORED, SENDER_ID, TILE_X, TILE_Y, PUSH_NS, SERVER_NS, RELAYED_BY, ORDER, SIZE = range(9)
WIDTH = 9
#: The columns of a served message (`serve_area`): what the pull response carries of each.
SENDER, SERVED_PUSH_NS, SERVED_SERVER_NS, SERVED_RELAYED_BY = range(4)

_DELIVERED, _SUPERSEDED = int(Outcome.DELIVERED), int(Outcome.SUPERSEDED)


@njit(cache=True)
def store_one(rows: np.ndarray, slot: int, sender: int, tile_x: int, tile_y: int, push_ns: int, now_ns: int,
              size: int, relayed_by: int, order: int) -> int:
    """Keep a message as `sender`'s latest (DELIVERED, in its row `slot`) unless the row holds a newer one,
    or, for a copy a relay pushed (`relayed_by` >= 0), the same one (SUPERSEDED). A message that moves into
    a tile (new, or from another) takes place `order` there; one that replaces its sender's in the same tile
    keeps its."""
    if rows[slot, STORED]:
        if rows[slot, PUSH_NS] > push_ns or (relayed_by >= 0 and rows[slot, PUSH_NS] == push_ns):
            return _SUPERSEDED
        if rows[slot, TILE_X] != tile_x or rows[slot, TILE_Y] != tile_y:
            rows[slot, ORDER] = order
    else:
        rows[slot, ORDER] = order
    rows[slot, STORED] = 1
    rows[slot, SENDER_ID] = sender
    rows[slot, TILE_X] = tile_x
    rows[slot, TILE_Y] = tile_y
    rows[slot, PUSH_NS] = push_ns
    rows[slot, SERVER_NS] = now_ns
    rows[slot, RELAYED_BY] = relayed_by
    rows[slot, SIZE] = size
    return _DELIVERED


@njit(cache=True)
def store_many(rows: np.ndarray, slots: np.ndarray, senders: np.ndarray, tile_x: np.ndarray, tile_y: np.ndarray,
               push_ns: np.ndarray, now_ns: int, sizes: np.ndarray, relayed_by: int, first_order: int) -> np.ndarray:
    """`store_one` for each message in turn (the i-th takes place `first_order + i`); their outcomes."""
    outcomes = np.empty(senders.size, np.int64)
    for i in range(senders.size):
        outcomes[i] = store_one(rows, slots[i], senders[i], tile_x[i], tile_y[i], push_ns[i], now_ns, sizes[i],
                                relayed_by, first_order + i)
    return outcomes


@njit(cache=True)
def serve_area(rows: np.ndarray, requester: int, tile_x: int, tile_y: int, rings: int, horizon_ns: int,
               keys: np.ndarray) -> tuple[np.ndarray, int]:
    """The fresh messages (pushed at or after `horizon_ns`) of tile (tile_x, tile_y) and its `rings` rings of
    neighbours but the requester's, deleting the stale ones met there: (served rows, n x 4 by the columns
    above; their payload bytes). Order: tile by tile (x outer, y inner), then by place in the tile, as one
    sort of keys (tile, place, slot) packed in int64 in `keys` (scratch, one per row)."""
    width = 2 * rings + 1
    places = 1  # above every place in use
    for slot in range(rows.shape[0]):
        places = max(places, rows[slot, ORDER] + 1)
    n = 0
    for slot in range(rows.shape[0]):
        dx, dy = rows[slot, TILE_X] - tile_x, rows[slot, TILE_Y] - tile_y
        if not rows[slot, STORED] or abs(dx) > rings or abs(dy) > rings:
            continue
        if rows[slot, PUSH_NS] < horizon_ns:
            rows[slot, STORED] = 0  # stale: it can never be served again
        elif rows[slot, SENDER_ID] != requester:
            tile = (dx + rings) * width + dy + rings
            keys[n] = (tile * places + rows[slot, ORDER]) * rows.shape[0] + slot
            n += 1
    ranked = np.sort(keys[:n])
    served = np.empty((n, 4), np.int64)
    payload_bytes = 0
    for i in range(n):
        slot = ranked[i] % rows.shape[0]
        served[i, SENDER] = rows[slot, SENDER_ID]
        served[i, SERVED_PUSH_NS] = rows[slot, PUSH_NS]
        served[i, SERVED_SERVER_NS] = rows[slot, SERVER_NS]
        served[i, SERVED_RELAYED_BY] = rows[slot, RELAYED_BY]
        payload_bytes += rows[slot, SIZE]
    return served, payload_bytes
