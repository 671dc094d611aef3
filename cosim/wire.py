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


def _raw_records(payload: bytes) -> tuple[bytes, int] | None:
    """The packed records of a frame without Q-tables, as bytes, and their count (None: Q-table frame)."""
    n = len(payload)
    if n < PLAIN_FRAME_SIZE or payload[0] != WIRE_VERSION:
        raise _fail(f"{n} bytes, version {payload[0] if n else None}")
    flags = payload[1]
    if flags == 0:
        if n != PLAIN_FRAME_SIZE:
            raise _fail(f"{n} bytes for a plain record of {RECORD_SIZE}")
        return payload[1:], 1
    if flags != HAS_PIGGYBACK:
        return None
    count = payload[PLAIN_FRAME_SIZE] if n > PLAIN_FRAME_SIZE else -1
    if count < 1 or n != PLAIN_FRAME_SIZE + 1 + count * RECORD_SIZE:
        raise _fail(f"{n} bytes do not hold a record and {count} piggybacked records")
    inner = payload[PLAIN_FRAME_SIZE + 1:]
    if any(inner[i * RECORD_SIZE] for i in range(count)):
        raise _fail("piggybacked records may carry neither Q-tables nor piggybacks")
    return payload[1:PLAIN_FRAME_SIZE] + inner, count + 1


def _checked(records: np.ndarray) -> np.ndarray:
    if (records["road"] > _MAX_ROAD).any():
        raise _fail("unknown road code")
    return records


def parse(payload: bytes) -> Parsed:
    """The records of one frame; raises ValueError on malformed bytes."""
    raw = _raw_records(payload)
    if raw is None:
        return split_frames(decode_many([payload]))[0]
    records = _checked(np.frombuffer(raw[0], RECORD_DTYPE))
    return Parsed(records, np.arange(raw[1]) > 0, None)


def split_frames(batch: MessageBatch) -> list[Parsed]:
    """A decoded batch cut back into its frames (Q-table rows renumbered within each frame)."""
    records = records_of(batch)
    rows = np.searchsorted(batch.frame, np.arange(batch.n_frames + 1)).tolist()
    entries = np.searchsorted(batch.q_row, rows).tolist()
    out = []
    for f in range(batch.n_frames):
        r0, r1, e0, e1 = rows[f], rows[f + 1], entries[f], entries[f + 1]
        q = None
        if e1 > e0:
            q = QPart(batch.q_row[e0:e1] - r0, batch.q_index[e0:e1], batch.q_value[e0:e1], batch.q_visits[e0:e1])
        out.append(Parsed(records[r0:r1], batch.relayed[r0:r1], q))
    return out


class FrameParser:
    """Frames parsed many at a time, memoised by their bytes; the memo empties when it would pass
    `max_entries`. The frames a batch does not find in the memo are parsed together (one
    `decode_many` for all those carrying Q-tables).

    For frames without Q-tables the memo keeps the packed record bytes, so a batch of frames becomes
    one `np.frombuffer` over their joined records.
    """

    def __init__(self, max_entries: int = 16384) -> None:
        self.max_entries = max_entries
        self._memo: dict[bytes, tuple[bytes, int] | Parsed] = {}

    def _fill(self, payloads: list[bytes]) -> None:
        """Parse the payloads not in the memo yet; the Q-table frames among them in one decode_many."""
        memo = self._memo
        missing = [p for p in payloads if p not in memo]
        if not missing:
            return
        missing = list(dict.fromkeys(missing))
        if len(memo) + len(missing) > self.max_entries:
            memo.clear()
            missing = list(dict.fromkeys(payloads))
        q_frames = []
        for payload in missing:
            raw = _raw_records(payload)
            if raw is None:
                q_frames.append(payload)
            else:
                memo[payload] = raw
        if q_frames:
            memo.update(zip(q_frames, split_frames(decode_many(q_frames)), strict=True))

    def __call__(self, payload: bytes) -> Parsed:
        return self.many([payload])[0]

    def many(self, payloads: list[bytes]) -> tuple[Parsed, np.ndarray]:
        """The records of several frames, in order, and the number of records of each frame."""
        self._fill(payloads)
        memo = self._memo
        entries = [memo[p] for p in payloads]
        if Parsed not in set(map(type, entries)):  # every frame without Q-tables
            raw, counts = zip(*entries, strict=True) if entries else ((), ())
            sizes = np.array(counts, dtype=np.int64)
            records = _checked(np.frombuffer(b"".join(raw), RECORD_DTYPE))
            relayed = np.ones(records.size, dtype=bool)
            relayed[np.cumsum(sizes) - sizes] = False
            return Parsed(records, relayed, None), sizes
        parts = [e if isinstance(e, Parsed) else Parsed(np.frombuffer(e[0], RECORD_DTYPE), np.arange(e[1]) > 0, None)
                 for e in entries]
        sizes = np.fromiter((p.records.size for p in parts), dtype=np.int64, count=len(parts))
        # Joining the raw bytes is much cheaper than np.concatenate of packed structured arrays.
        records = np.frombuffer(b"".join(p.records.tobytes() for p in parts), RECORD_DTYPE)
        relayed = np.concatenate([p.relayed for p in parts])
        q = None
        if any(p.q is not None for p in parts):
            offsets = np.cumsum(sizes) - sizes
            qs = [(p.q, off) for p, off in zip(parts, offsets, strict=True) if p.q is not None]
            q = QPart(np.concatenate([part.row + off for part, off in qs]),
                      *(np.concatenate([getattr(part, f) for part, _ in qs]) for f in ("index", "value", "visits")))
        return Parsed(records, relayed, q), sizes
