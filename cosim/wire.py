"""The hot path of the wire format: frames as numpy record arrays, parsed once per distinct payload.

A plain frame (no Q-table) is `version | record | [count | count x record]`, so its records are
read straight from the bytes with `np.frombuffer` (the layout is `message_batch.RECORD_DTYPE`).
Frames carrying Q-tables go through `message_batch.decode_many`. The same payload bytes reach
many receivers (an 802.11p broadcast, a message served to every puller of its tile), so parsed
frames are memoised by their bytes: the result is a pure function of the bytes received.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from cosim.message_batch import PLAIN_FRAME_DTYPE, RECORD_DTYPE, MessageBatch, decode_many
from cosim.messages import FLOAT_FIELDS, HAS_PIGGYBACK, PLAIN_FRAME_SIZE, RECORD_SIZE, WIRE_VERSION, RoadCode

_MAX_ROAD = max(RoadCode)


class QPart(NamedTuple):
    """Sparse Q-table entries of a frame's records: entry j belongs to record `row[j]`."""

    row: np.ndarray
    index: np.ndarray
    value: np.ndarray
    visits: np.ndarray


class Parsed(NamedTuple):
    """A frame's records (head first, then the piggybacked ones) and their Q-table entries."""

    records: np.ndarray
    relayed: np.ndarray
    q: QPart | None


def plain_frames(records: np.ndarray) -> list[bytes]:
    """One frame per record (records without Q-table or piggyback: flags 0)."""
    frames = np.empty(records.size, PLAIN_FRAME_DTYPE)
    frames["version"] = WIRE_VERSION
    frames["record"] = records
    raw = frames.tobytes()
    return [raw[i:i + PLAIN_FRAME_SIZE] for i in range(0, len(raw), PLAIN_FRAME_SIZE)]


def records_of(batch: MessageBatch) -> np.ndarray:
    """The rows of a MessageBatch as a record array (flags cleared)."""
    rec = np.zeros(batch.n_rows, RECORD_DTYPE)
    for name in ("sender_id", "timestamp_ns", *FLOAT_FIELDS, "road"):
        rec[name] = getattr(batch, name)
    return rec


def _fail(why: str) -> ValueError:
    return ValueError(f"malformed awareness frame: {why}")


def parse(payload: bytes) -> Parsed:
    """The records of one frame; raises ValueError on malformed bytes."""
    n = len(payload)
    if n < PLAIN_FRAME_SIZE or payload[0] != WIRE_VERSION:
        raise _fail(f"{n} bytes, version {payload[0] if n else None}")
    flags = payload[1]
    if flags == 0 and n == PLAIN_FRAME_SIZE:
        head = np.frombuffer(payload, RECORD_DTYPE, 1, 1)
        records, relayed = head, np.zeros(1, bool)
    elif flags == HAS_PIGGYBACK:
        count = payload[PLAIN_FRAME_SIZE] if n > PLAIN_FRAME_SIZE else -1
        if count < 1 or n != PLAIN_FRAME_SIZE + 1 + count * RECORD_SIZE:
            raise _fail(f"{n} bytes do not hold a record and {count} piggybacked records")
        inner = np.frombuffer(payload, RECORD_DTYPE, count, PLAIN_FRAME_SIZE + 1)
        if inner["flags"].any():
            raise _fail("piggybacked records may carry neither Q-tables nor piggybacks")
        records = np.frombuffer(payload[1:PLAIN_FRAME_SIZE] + payload[PLAIN_FRAME_SIZE + 1:], RECORD_DTYPE)
        relayed = np.arange(count + 1) > 0
    else:
        batch = decode_many([payload])
        q = QPart(batch.q_row, batch.q_index, batch.q_value, batch.q_visits) if batch.q_row.size else None
        return Parsed(records_of(batch), batch.relayed, q)
    if (records["road"] > _MAX_ROAD).any():
        raise _fail("unknown road code")
    return Parsed(records, relayed, None)


class FrameParser:
    """`parse` memoised by payload bytes; the memo is emptied whenever it reaches `max_entries`."""

    def __init__(self, max_entries: int = 8192) -> None:
        self.max_entries = max_entries
        self._memo: dict[bytes, Parsed] = {}

    def __call__(self, payload: bytes) -> Parsed:
        parsed = self._memo.get(payload)
        if parsed is None:
            if len(self._memo) >= self.max_entries:
                self._memo.clear()
            parsed = self._memo[payload] = parse(payload)
        return parsed

    def many(self, payloads: list[bytes]) -> tuple[Parsed, np.ndarray]:
        """The records of several frames, in order, and the number of records of each frame."""
        parts = [self(p) for p in payloads]
        sizes = np.fromiter((p.records.size for p in parts), dtype=np.int64, count=len(parts))
        if len(parts) == 1:
            return parts[0], sizes
        # Joining the raw bytes is much cheaper than np.concatenate of packed structured arrays.
        records = np.frombuffer(b"".join(p.records.tobytes() for p in parts), RECORD_DTYPE)
        relayed = np.concatenate([p.relayed for p in parts])
        q = None
        if any(p.q is not None for p in parts):
            offsets = np.cumsum([0] + [p.records.size for p in parts[:-1]])
            qs = [(p.q, off) for p, off in zip(parts, offsets, strict=True) if p.q is not None]
            q = QPart(np.concatenate([part.row + off for part, off in qs]),
                      *(np.concatenate([getattr(part, f) for part, _ in qs]) for f in ("index", "value", "visits")))
        return Parsed(records, relayed, q), sizes
