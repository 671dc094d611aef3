"""The awareness frames' compact binary codec: one `encode`, one `decode` (the length is what the radios send),
and `unpiggyback`, which cuts a relay's frame into its messages' own frames by slicing (no re-encoding).

Wire format, version 1, little-endian. A frame is::

    version u8 | record | [q-table] | [count u8 | count x record]   (the bracket iff flags & HAS_PIGGYBACK)

and a record is ``flags u8 | MESSAGE`` (`cosim.awareness`; 50 B)::

    flags u8 | sender_id u32 | timestamp_ns i64 | 9 x f32 | road u8
    q-table: n u32 | n x index (u16, or u32 if flags & Q_INDEX_32) | n x value f32
             | n x visits (u16, or u32 if flags & Q_VISITS_32)

A plain frame is 51 bytes; a q-table adds 4 + 8 bytes per entry (12 with wide fields). Widths are
always the narrowest that fits and a record without Q-entries has no q-table, so every valid frame
has one encoding. Piggybacked records (relayed
messages) carry neither a Q-table nor piggybacks of their own (flags 0).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.lib.recfunctions import structured_to_unstructured

from cosim.awareness import FLOAT_FIELDS, MAX_PIGGYBACK, MESSAGE, Frames, QTables, RoadCode

WIRE_VERSION = 1
HAS_Q = 0x01
Q_INDEX_32 = 0x02
Q_VISITS_32 = 0x04
HAS_PIGGYBACK = 0x08
U16_MAX = 0xFFFF
RECORD = np.dtype([("flags", "u1"), ("message", MESSAGE)])
RECORD_SIZE = RECORD.itemsize  # 50
PLAIN_FRAME_SIZE = 1 + RECORD_SIZE  # 51
Q_COUNT = np.dtype("<u4")
Q_VALUE = np.dtype("<f4")
Q_NARROW, Q_WIDE = np.dtype("<u2"), np.dtype("<u4")  # a Q-entry's index and visits: u16, or u32 if flagged
#: Parsed frames a decode memo keeps before it starts afresh.
MEMO_MAX_FRAMES = 16384


def encode(frames: Frames) -> list[bytes]:
    """The bytes of every frame (`decode` gives them back exactly); the rows must be valid messages
    (the application makes them so, and `decode` rejects any that are not)."""
    heads, sizes = frames.heads, frames.sizes
    if sizes.max(initial=1) > 1 + MAX_PIGGYBACK:
        raise _fail(f"at most {MAX_PIGGYBACK} piggybacked messages per frame")
    flags = np.zeros(frames.rows.size, dtype=np.uint8)
    flags[heads[sizes > 1]] = HAS_PIGGYBACK
    q = frames.q
    if q is not None and q.row.size:
        flags |= _checked_q_flags(frames, q)
    records = np.empty(frames.rows.size, RECORD)
    records["flags"] = flags
    records["message"] = frames.rows
    raw = records.tobytes()
    entries = np.searchsorted(q.row, np.arange(frames.rows.size + 1)).tolist() if q is not None else []
    out: list[bytes] = []
    for head, size, f in zip(heads.tolist(), sizes.tolist(), flags[heads].tolist(), strict=True):
        parts = [bytes((WIRE_VERSION,)), raw[head * RECORD_SIZE:(head + 1) * RECORD_SIZE]]
        if f & HAS_Q:
            e = slice(entries[head], entries[head + 1])
            parts += [np.array([e.stop - e.start], Q_COUNT).tobytes(),
                      q.index[e].astype(_width(f, Q_INDEX_32)).tobytes(),
                      q.value[e].astype(Q_VALUE).tobytes(),
                      q.visits[e].astype(_width(f, Q_VISITS_32)).tobytes()]
        if size > 1:
            parts += [bytes((size - 1,)), raw[(head + 1) * RECORD_SIZE:(head + size) * RECORD_SIZE]]
        out.append(b"".join(parts))
    return out


def piggyback_room(own_bytes: np.ndarray, max_bytes: int) -> np.ndarray:
    """How many messages fit piggybacked in a frame of at most `max_bytes` whose own part (version, record,
    Q-table) is `own_bytes` long: one count byte, then a record each (the wire format above)."""
    return np.maximum((max_bytes - 1 - np.asarray(own_bytes, np.int64)) // RECORD_SIZE, 0)


def q_entry_room(q: QTables, n_rows: int, max_bytes: np.ndarray) -> np.ndarray:
    """How many Q-entries the own frame (no piggybacks) of each of `n_rows` rows can carry in at most
    `max_bytes[r]` bytes, at the widths its entries need now (a subset never needs wider ones)."""
    flags = _q_flags(q, n_rows)
    index_bytes, visits_bytes = (np.where(flags & bit, Q_WIDE.itemsize, Q_NARROW.itemsize)
                                 for bit in (Q_INDEX_32, Q_VISITS_32))
    entry_bytes = index_bytes + Q_VALUE.itemsize + visits_bytes
    return np.maximum((np.asarray(max_bytes, np.int64) - PLAIN_FRAME_SIZE - Q_COUNT.itemsize) // entry_bytes, 0)


def _width(flags: int, bit: int) -> np.dtype:
    """The dtype of a Q-entry field (index or visits) whose wide-field flag is `bit`."""
    return Q_WIDE if flags & bit else Q_NARROW


def _q_flags(q: QTables, n: int) -> np.ndarray:
    """Record flag bits of each of `n` rows for its Q-table: present, and the wide fields it needs."""
    max_index, max_visits = np.zeros(n, np.int64), np.zeros(n, np.int64)
    np.maximum.at(max_index, q.row, np.asarray(q.index, np.int64))
    np.maximum.at(max_visits, q.row, np.asarray(q.visits, np.int64))
    flags = np.where(np.bincount(q.row, minlength=n) > 0, HAS_Q, 0) | np.where(max_index > U16_MAX, Q_INDEX_32, 0)
    return (flags | np.where(max_visits > U16_MAX, Q_VISITS_32, 0)).astype(np.uint8)


def _checked_q_flags(frames: Frames, q: QTables) -> np.ndarray:
    """`_q_flags` of the frames' rows, once the Q-tables are checked to be encodable."""
    if frames.relayed[q.row].any():
        raise _fail("piggybacked messages travel without Q-tables")
    with np.errstate(over="ignore"):
        finite = np.isfinite(np.asarray(q.value, np.float32)).all()
    if not finite:
        raise _fail("q-table values must be finite float32")
    return _q_flags(q, frames.rows.size)


class _Split(NamedTuple):
    """A frame cut into its records (joined bytes) and its head's Q-table (row 0), checked."""

    records: bytes
    count: int
    q: QTables | None


def decode(payloads: Sequence[bytes], memo: dict[bytes, _Split] | None = None) -> Frames:
    """The frames of these payloads, in order; malformed or non-canonical bytes raise ValueError.

    A payload already in `memo` (kept by the caller: the same bytes reach many receivers) is not parsed
    again; the memo starts afresh when it would pass MEMO_MAX_FRAMES.
    """
    memo = {} if memo is None else memo
    missing = [p for p in dict.fromkeys(payloads) if p not in memo]
    if len(memo) + len(missing) > MEMO_MAX_FRAMES:
        memo.clear()
        missing = list(dict.fromkeys(payloads))
    split = {payload: _split(payload) for payload in missing}
    if split:
        _check(np.frombuffer(b"".join(s.records for s in split.values()), RECORD)["message"])
        memo.update(split)
    parts = [memo[p] for p in payloads]
    rows = np.frombuffer(b"".join(p.records for p in parts), RECORD)["message"]
    counts = np.fromiter((p.count for p in parts), dtype=np.int64, count=len(parts))
    relayed = np.ones(rows.size, dtype=bool)
    relayed[np.cumsum(counts) - counts] = False
    offsets = (np.cumsum(counts) - counts).tolist()
    with_q = [(p.q, offset) for p, offset in zip(parts, offsets, strict=True) if p.q is not None]
    if not with_q:
        return Frames(rows, relayed)
    q = QTables(np.concatenate([part.row + offset for part, offset in with_q]),
                *(np.concatenate([getattr(part, f) for part, _ in with_q]) for f in ("index", "value", "visits")))
    return Frames(rows, relayed, q)


def unpiggyback(payload: bytes) -> tuple[bytes, np.ndarray, list[bytes]]:
    """A frame cut, by slicing its bytes, into its head's own frame (with its Q-table), the piggybacked
    rows (MESSAGE) and each of those as a plain frame of its own: `decode` of the pieces gives the frame's
    rows back. `payload` is one that `encode` made."""
    flags = payload[1]
    if not flags & HAS_PIGGYBACK:
        return payload, np.empty(0, MESSAGE), []
    offset = _q_table(payload, PLAIN_FRAME_SIZE, flags)[1] if flags & HAS_Q else PLAIN_FRAME_SIZE
    head = payload[:1] + bytes((flags & ~HAS_PIGGYBACK,)) + payload[2:offset]
    inner = payload[offset + 1:]
    version = bytes((WIRE_VERSION,))
    frames = [version + inner[i:i + RECORD_SIZE] for i in range(0, len(inner), RECORD_SIZE)]
    return head, np.frombuffer(inner, RECORD)["message"], frames


def _fail(why: str) -> ValueError:
    return ValueError(f"malformed awareness frame: {why}")


def _split(payload: bytes) -> _Split:
    """Walk a frame's headers: its records' bytes and its Q-table (checked but for the message fields)."""
    if not isinstance(payload, bytes | bytearray):
        raise _fail(f"expected bytes, got {type(payload).__name__}")
    payload = bytes(payload)
    if len(payload) < PLAIN_FRAME_SIZE or payload[0] != WIRE_VERSION:
        raise _fail(f"{len(payload)} bytes, version {payload[0] if payload else None} (expected {WIRE_VERSION})")
    flags = payload[1]
    if flags & ~(HAS_Q | Q_INDEX_32 | Q_VISITS_32 | HAS_PIGGYBACK) or (flags & (Q_INDEX_32 | Q_VISITS_32)
                                                                       and not flags & HAS_Q):
        raise _fail(f"invalid record flags 0x{flags:02x}")
    offset = PLAIN_FRAME_SIZE
    q = None
    if flags & HAS_Q:
        q, offset = _q_table(payload, offset, flags)
    head = payload[1:PLAIN_FRAME_SIZE]
    if not flags & HAS_PIGGYBACK:
        if offset != len(payload):
            raise _fail(f"{len(payload) - offset} trailing bytes after the frame")
        return _Split(head, 1, q)
    count = payload[offset] if offset < len(payload) else 0
    inner = payload[offset + 1:]
    if count == 0 or len(inner) != count * RECORD_SIZE:
        raise _fail(f"{len(payload)} bytes do not hold a record and {count} piggybacked records")
    if inner[::RECORD_SIZE] != bytes(count):  # every piggybacked record's flags byte is 0
        raise _fail("piggybacked records may carry neither Q-tables nor piggybacks")
    return _Split(head + inner, count + 1, q)


def _q_table(payload: bytes, offset: int, flags: int) -> tuple[QTables, int]:
    """The head's Q-table at `offset` and the offset after it."""
    if len(payload) < offset + Q_COUNT.itemsize:
        raise _fail("truncated frame (q-table count)")
    n = int(np.frombuffer(payload, Q_COUNT, 1, offset)[0])
    if n == 0:
        raise _fail("an empty q-table is sent as none (non-canonical frame)")
    offset += Q_COUNT.itemsize
    index_dtype, visits_dtype = _width(flags, Q_INDEX_32), _width(flags, Q_VISITS_32)
    size = n * (index_dtype.itemsize + Q_VALUE.itemsize + visits_dtype.itemsize)
    if len(payload) < offset + size:
        raise _fail("truncated frame (q-table entries)")
    index = np.frombuffer(payload, index_dtype, n, offset).astype(np.int64)
    value = np.frombuffer(payload, Q_VALUE, n, offset + n * index_dtype.itemsize).astype(np.float64)
    visits = np.frombuffer(payload, visits_dtype, n, offset + n * (index_dtype.itemsize + Q_VALUE.itemsize)
                           ).astype(np.int64)
    if (np.diff(index) <= 0).any() or not np.isfinite(value).all():
        raise _fail("q-table indices must be strictly increasing and values finite")
    wide = (Q_INDEX_32 if n and index.max() > U16_MAX else 0) | (Q_VISITS_32 if n and visits.max() > U16_MAX else 0)
    if wide != flags & (Q_INDEX_32 | Q_VISITS_32):
        raise _fail("q-table field widths are not the narrowest (non-canonical frame)")
    return QTables(np.zeros(n, dtype=np.int64), index, value, visits), offset + size


def _check(rows: np.ndarray) -> None:
    """Message fields a frame may not hold: an unknown road code, NaN or infinite floats (but +inf headway)."""
    if (rows["road"] > max(RoadCode)).any():
        raise _fail("unknown road code")
    values = structured_to_unstructured(rows[list(FLOAT_FIELDS)])  # (rows, fields), a view: one pass for all
    ok = np.isfinite(values)
    ok[:, FLOAT_FIELDS.index("headway_s")] |= rows["headway_s"] == np.inf
    if not ok.all():
        name = FLOAT_FIELDS[int(np.flatnonzero(~ok.all(axis=0))[0])]
        raise _fail(f"{name} must be finite" + (" or +inf" if name == "headway_s" else ""))
