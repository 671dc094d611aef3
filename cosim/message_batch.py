"""Many awareness messages at once, as columns: the fast path for a fleet's t_u and for pull responses.

A `MessageBatch` holds one row per message; rows are grouped into frames (what one transmission
carries): the first row of a frame is the sender's own message, the following rows (``relayed``)
are the messages it piggybacks. Sparse Q-tables are flat over entries, entry j belonging to row
`q_row[j]`. `encode_many` / `decode_many` produce and parse exactly the bytes of
`cosim.messages.encode` / `decode`, with the fixed-size parts packed and unpacked as one numpy
structured array (a batch of plain frames decodes without any per-frame Python).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, fields

import numpy as np

from cosim.messages import (
    FLOAT_FIELDS,
    HAS_PIGGYBACK,
    HAS_Q,
    MAX_PIGGYBACK,
    PLAIN_FRAME_SIZE,
    Q_COUNT,
    Q_INDEX_32,
    Q_VISITS_32,
    RECORD_FLAGS,
    RECORD_SIZE,
    U16_MAX,
    WIRE_VERSION,
    AwarenessMessage,
    RoadCode,
    SparseQTable,
)

RECORD_DTYPE = np.dtype(
    [("flags", "u1"), ("sender_id", "<u4"), ("timestamp_ns", "<i8")]
    + [(name, "<f4") for name in FLOAT_FIELDS]
    + [("road", "u1")]
)
PLAIN_FRAME_DTYPE = np.dtype([("version", "u1"), ("record", RECORD_DTYPE)])
assert RECORD_DTYPE.itemsize == RECORD_SIZE and PLAIN_FRAME_DTYPE.itemsize == PLAIN_FRAME_SIZE


@dataclass(frozen=True, eq=False)
class MessageBatch:
    """Columns of messages grouped into frames; floats hold float32 values (the wire precision)."""

    frame: np.ndarray  # int64, 0, 0, 1, 2, 2, ...: frame of each row
    relayed: np.ndarray  # bool, True for piggybacked rows
    sender_id: np.ndarray  # uint32
    timestamp_ns: np.ndarray  # int64
    x_m: np.ndarray
    y_m: np.ndarray
    speed_m_s: np.ndarray
    accel_m_s2: np.ndarray
    heading_deg: np.ndarray
    headway_s: np.ndarray  # +inf: no leader
    reward: np.ndarray
    learning_rate: np.ndarray
    discount_factor: np.ndarray
    road: np.ndarray  # uint8 RoadCode
    has_q: np.ndarray  # bool: the row carries a (possibly empty) Q-table
    q_row: np.ndarray  # int64, non-decreasing
    q_index: np.ndarray  # uint32, strictly increasing within a row
    q_value: np.ndarray  # float32
    q_visits: np.ndarray  # uint32

    def __post_init__(self) -> None:
        n = np.shape(self.frame)[0] if np.ndim(self.frame) == 1 else -1
        self._set("frame", np.int64, n)
        self._set("relayed", bool, n)
        self._set("sender_id", np.int64, n)
        self._set("timestamp_ns", np.int64, n)
        for name in FLOAT_FIELDS:
            self._set_float32(name, n)
        self._set("road", np.int64, n)
        self._set("has_q", bool, n)
        m = np.shape(self.q_row)[0] if np.ndim(self.q_row) == 1 else -1
        for name, dtype in (("q_row", np.int64), ("q_index", np.int64), ("q_visits", np.int64)):
            self._set(name, dtype, m)
        self._set_float32("q_value", m)
        self._check_structure()
        for name, dtype in (("sender_id", np.uint32), ("road", np.uint8), ("q_index", np.uint32),
                            ("q_visits", np.uint32), ("q_value", np.float32)):
            object.__setattr__(self, name, getattr(self, name).astype(dtype))

    def _set(self, name: str, dtype: type, n: int) -> None:
        a = np.asarray(getattr(self, name))
        if a.ndim != 1 or a.shape[0] != n:
            raise ValueError(f"MessageBatch.{name} must be 1-D with one value per row/entry")
        if dtype is not bool and a.size and not np.issubdtype(a.dtype, np.integer):
            raise ValueError(f"MessageBatch.{name} must hold integers")
        object.__setattr__(self, name, a.astype(dtype))

    def _set_float32(self, name: str, n: int) -> None:
        with np.errstate(over="ignore", invalid="ignore"):  # NaN/overflow are reported below
            a = np.asarray(getattr(self, name), dtype=np.float64)
            if a.ndim != 1 or a.shape[0] != n:
                raise ValueError(f"MessageBatch.{name} must be 1-D with one value per row/entry")
            q = a.astype(np.float32).astype(np.float64)
        ok = np.isfinite(q) | ((a == np.inf) if name == "headway_s" else False)
        if not ok.all():
            raise ValueError(f"MessageBatch.{name} must be finite float32"
                             + (" or +inf" if name == "headway_s" else ""))
        object.__setattr__(self, name, q)

    def _check_structure(self) -> None:
        n, frame = self.frame.size, self.frame
        if n and (frame[0] != 0 or not np.isin(np.diff(frame), (0, 1)).all()):
            raise ValueError("MessageBatch.frame must be 0, then each row the same frame or the next")
        first = np.ones(n, dtype=bool)
        first[1:] = frame[1:] != frame[:-1]
        if not np.array_equal(self.relayed, ~first):
            raise ValueError("MessageBatch.relayed must be False exactly for the first row of each frame")
        if n and np.bincount(frame).max() > 1 + MAX_PIGGYBACK:
            raise ValueError(f"MessageBatch: at most {MAX_PIGGYBACK} piggybacked messages per frame")
        if ((self.sender_id < 0) | (self.sender_id > 0xFFFF_FFFF)).any() or (self.timestamp_ns < 0).any():
            raise ValueError("MessageBatch: sender_id must fit uint32 and timestamp_ns be >= 0")
        if ((self.road < 0) | (self.road > max(RoadCode))).any():
            raise ValueError("MessageBatch.road must be a RoadCode")
        row, index = self.q_row, self.q_index
        if row.size and (row.min() < 0 or row.max() >= n or (np.diff(row) < 0).any()
                         or not self.has_q[row].all()):
            raise ValueError("MessageBatch.q_row must be non-decreasing rows that have has_q set")
        same_row = row[1:] == row[:-1]
        if (np.diff(index)[same_row] <= 0).any():
            raise ValueError("MessageBatch.q_index must be strictly increasing within a row")
        for name, values in (("q_index", index), ("q_visits", self.q_visits)):
            if values.size and (values.min() < 0 or values.max() > 0xFFFF_FFFF):
                raise ValueError(f"MessageBatch.{name} must fit uint32")

    @property
    def n_rows(self) -> int:
        """Number of messages, piggybacked ones included."""
        return int(self.frame.size)

    @property
    def n_frames(self) -> int:
        """Number of frames (transmissions)."""
        return int(self.frame[-1]) + 1 if self.frame.size else 0

    @classmethod
    def from_columns(cls, *, q_row: np.ndarray | None = None, q_index: np.ndarray | None = None,
                     q_value: np.ndarray | None = None, q_visits: np.ndarray | None = None,
                     **columns: np.ndarray) -> MessageBatch:
        """One frame per row, no piggyback: each vehicle's own message, straight from fleet arrays.

        `columns` are sender_id, timestamp_ns, the float fields and road (scalars broadcast). Rows
        with at least one Q-entry carry a Q-table.
        """
        n = np.size(columns["sender_id"])
        cols = {k: np.broadcast_to(np.asarray(v), (n,)) for k, v in columns.items()}
        q = [q_row, q_index, q_value, q_visits]
        if all(a is None for a in q):
            q = [np.zeros(0, np.int64)] * 4
        elif any(a is None for a in q):
            raise ValueError("from_columns: give all of q_row, q_index, q_value, q_visits or none")
        has_q = np.bincount(np.asarray(q[0], dtype=np.int64), minlength=n)[:n] > 0
        return cls(frame=np.arange(n), relayed=np.zeros(n, bool), has_q=has_q, q_row=q[0], q_index=q[1],
                   q_value=q[2], q_visits=q[3], **cols)

    @classmethod
    def from_messages(cls, messages: Sequence[AwarenessMessage]) -> MessageBatch:
        """The rows of these frames (each message followed by its piggybacked ones)."""
        rows: list[tuple[int, bool, AwarenessMessage]] = []
        for f, msg in enumerate(messages):
            rows.append((f, False, msg))
            rows.extend((f, True, inner) for inner in msg.piggyback)
        tables = [(i, m.q_table) for i, (_, _, m) in enumerate(rows) if m.q_table is not None]
        cols = {name: [getattr(m, name) for _, _, m in rows] for name in
                ("sender_id", "timestamp_ns", *FLOAT_FIELDS)}
        return cls(
            frame=np.array([f for f, _, _ in rows], dtype=np.int64),
            relayed=np.array([r for _, r, _ in rows], dtype=bool),
            road=np.array([int(m.road) for _, _, m in rows], dtype=np.int64),
            has_q=np.array([m.q_table is not None for _, _, m in rows], dtype=bool),
            q_row=_concat([np.full(len(t), i) for i, t in tables], np.int64),
            q_index=_concat([t.index for _, t in tables], np.uint32),
            q_value=_concat([t.value for _, t in tables], np.float32),
            q_visits=_concat([t.visits for _, t in tables], np.uint32),
            **{k: np.array(v, dtype=np.float64 if k in FLOAT_FIELDS else np.int64) for k, v in cols.items()},
        )

    def to_messages(self) -> list[AwarenessMessage]:
        """One AwarenessMessage per frame, piggybacked rows attached to their frame's message."""
        bounds = np.searchsorted(self.q_row, np.arange(self.n_rows + 1))
        out: list[AwarenessMessage] = []
        pending: list[AwarenessMessage] = []
        for i in range(self.n_rows):
            q = None
            if self.has_q[i]:
                s = slice(bounds[i], bounds[i + 1])
                q = SparseQTable(self.q_index[s], self.q_value[s], self.q_visits[s])
            msg = AwarenessMessage(int(self.sender_id[i]), int(self.timestamp_ns[i]),
                                   *(float(getattr(self, f)[i]) for f in FLOAT_FIELDS),
                                   road=RoadCode(int(self.road[i])), q_table=q)
            if self.relayed[i]:
                pending.append(msg)
            else:
                _close(out, pending)
                out.append(msg)
        _close(out, pending)
        return out


def _close(out: list[AwarenessMessage], pending: list[AwarenessMessage]) -> None:
    """Attach the piggybacked messages collected so far to the last frame's message."""
    if pending:
        head = out[-1]
        out[-1] = AwarenessMessage(**{f.name: getattr(head, f.name) for f in fields(head)}
                                   | {"piggyback": tuple(pending)})
        pending.clear()


def _concat(arrays: list[np.ndarray], dtype: type) -> np.ndarray:
    return np.concatenate(arrays).astype(dtype) if arrays else np.zeros(0, dtype)


def _wire_flags(batch: MessageBatch) -> np.ndarray:
    """Record flags per row: Q-table present / wide fields needed / piggyback follows."""
    n = batch.n_rows
    max_index = np.zeros(n, np.int64)
    max_visits = np.zeros(n, np.int64)
    np.maximum.at(max_index, batch.q_row, batch.q_index.astype(np.int64))
    np.maximum.at(max_visits, batch.q_row, batch.q_visits.astype(np.int64))
    flags = np.where(batch.has_q, HAS_Q, 0)
    flags |= np.where(max_index > U16_MAX, Q_INDEX_32, 0) | np.where(max_visits > U16_MAX, Q_VISITS_32, 0)
    frame_rows = np.bincount(batch.frame, minlength=batch.n_frames)
    flags |= np.where(~batch.relayed & (frame_rows[batch.frame] > 1), HAS_PIGGYBACK, 0)
    return flags.astype(np.uint8)


def _records(batch: MessageBatch, flags: np.ndarray) -> np.ndarray:
    rec = np.empty(batch.n_rows, RECORD_DTYPE)
    rec["flags"] = flags
    for name in ("sender_id", "timestamp_ns", *FLOAT_FIELDS, "road"):
        rec[name] = getattr(batch, name)
    return rec


def encode_many(batch: MessageBatch) -> list[bytes]:
    """The bytes of every frame, identical to `encode` of each frame's message."""
    flags = _wire_flags(batch)
    rec = _records(batch, flags)
    if not flags.any():  # plain frames only: one structured array, sliced
        plain = np.empty(batch.n_rows, PLAIN_FRAME_DTYPE)
        plain["version"] = WIRE_VERSION
        plain["record"] = rec
        raw = plain.tobytes()
        return [raw[i:i + PLAIN_FRAME_SIZE] for i in range(0, len(raw), PLAIN_FRAME_SIZE)]
    raw = rec.tobytes()
    bounds = np.searchsorted(batch.q_row, np.arange(batch.n_rows + 1))
    frame_rows = np.bincount(batch.frame, minlength=batch.n_frames)
    frames: list[bytes] = []
    parts: list[bytes] = []
    for i in range(batch.n_rows):
        if not batch.relayed[i]:
            if parts:
                frames.append(b"".join(parts))
            parts = [bytes([WIRE_VERSION])]
        parts.append(raw[i * RECORD_SIZE:(i + 1) * RECORD_SIZE])
        if flags[i] & HAS_Q:
            s = slice(bounds[i], bounds[i + 1])
            parts += [Q_COUNT.pack(s.stop - s.start),
                      batch.q_index[s].astype("<u4" if flags[i] & Q_INDEX_32 else "<u2").tobytes(),
                      batch.q_value[s].astype("<f4").tobytes(),
                      batch.q_visits[s].astype("<u4" if flags[i] & Q_VISITS_32 else "<u2").tobytes()]
        if flags[i] & HAS_PIGGYBACK:
            parts.append(bytes([frame_rows[batch.frame[i]] - 1]))
    if parts:
        frames.append(b"".join(parts))
    return frames


def decode_many(frames: Sequence[bytes]) -> MessageBatch:
    """Parse many frames into one batch (row order: frame by frame, piggybacked rows after their head).

    Any malformed frame raises ValueError (naming the frame where it is a framing error), whenever
    `decode` would.
    """
    frames = list(frames)
    for i, data in enumerate(frames):
        if not isinstance(data, bytes | bytearray | memoryview):
            raise ValueError(f"decode_many: frame {i} is {type(data).__name__}, not bytes")
    buf = b"".join(frames)
    lengths = np.fromiter(map(len, frames), dtype=np.int64, count=len(frames))
    if (lengths == PLAIN_FRAME_SIZE).all():
        plain = np.frombuffer(buf, PLAIN_FRAME_DTYPE)
        bad = np.flatnonzero((plain["version"] != WIRE_VERSION) | (plain["record"]["flags"] != 0))
        if bad.size:
            _scan_frame(bytes(frames[bad[0]]), int(bad[0]), 0, _Scan())  # raises the precise error
            raise ValueError(f"decode_many: frame {bad[0]}: invalid frame")
        rec = plain["record"]
        scan = _Scan(frame=list(range(len(frames))), relayed=[False] * len(frames))
    else:
        scan = _Scan()
        starts = np.concatenate([[0], np.cumsum(lengths)])
        for i, data in enumerate(frames):
            _scan_frame(bytes(data), i, int(starts[i]), scan)
        u8 = np.frombuffer(buf, np.uint8)
        offsets = np.asarray(scan.offset, dtype=np.int64)
        rec = u8[offsets[:, None] + np.arange(RECORD_SIZE)].view(RECORD_DTYPE).reshape(-1)
    q = [_q_column(buf, scan, k) for k in range(3)]
    try:
        batch = MessageBatch(
            frame=np.asarray(scan.frame, np.int64), relayed=np.asarray(scan.relayed, bool),
            has_q=(rec["flags"] & HAS_Q) > 0, road=rec["road"],
            q_row=np.repeat(np.asarray(scan.q_row, np.int64), np.asarray(scan.q_n, np.int64)),
            q_index=q[0], q_value=q[1], q_visits=q[2],
            **{name: rec[name] for name in ("sender_id", "timestamp_ns", *FLOAT_FIELDS)},
        )
    except ValueError as exc:
        raise ValueError(f"decode_many: {exc}") from None
    if not np.array_equal(_wire_flags(batch), rec["flags"]):
        raise ValueError("decode_many: q-table field widths are not the narrowest (non-canonical frame)")
    return batch


@dataclass
class _Scan:
    """Where the records and Q-table arrays of the frames are, found by walking their headers."""

    frame: list[int] = field(default_factory=list)
    relayed: list[bool] = field(default_factory=list)
    offset: list[int] = field(default_factory=list)  # of each record in the joined buffer
    q_row: list[int] = field(default_factory=list)
    q_n: list[int] = field(default_factory=list)
    q_at: list[tuple[int, int, str, str]] = field(default_factory=list)  # offset, n, index/visits dtype


def _scan_frame(data: bytes, i: int, base: int, scan: _Scan) -> None:
    def fail(why: str) -> None:
        raise ValueError(f"decode_many: frame {i}: {why}")

    if not data:
        fail("empty frame")
    if data[0] != WIRE_VERSION:
        fail(f"unsupported wire version {data[0]} (expected {WIRE_VERSION})")
    offset = 1
    count = 1
    k = 0
    while k < count:
        if len(data) < offset + RECORD_SIZE:
            fail("truncated frame (record)")
        flags = data[offset]
        if flags & HAS_PIGGYBACK and k > 0:
            fail("piggybacked message carries piggybacks (nesting deeper than one level)")
        wide_without_q = flags & (Q_INDEX_32 | Q_VISITS_32) and not flags & HAS_Q
        if flags & ~(RECORD_FLAGS | HAS_PIGGYBACK) or wide_without_q:
            fail(f"invalid record flags 0x{flags:02x}")
        scan.frame.append(i)
        scan.relayed.append(k > 0)
        scan.offset.append(base + offset)
        offset += RECORD_SIZE
        if flags & HAS_Q:
            if len(data) < offset + Q_COUNT.size:
                fail("truncated frame (q-table count)")
            (n,) = Q_COUNT.unpack_from(data, offset)
            index_dtype, visits_dtype = ("<u4" if flags & Q_INDEX_32 else "<u2",
                                         "<u4" if flags & Q_VISITS_32 else "<u2")
            size = n * (np.dtype(index_dtype).itemsize + 4 + np.dtype(visits_dtype).itemsize)
            if len(data) < offset + Q_COUNT.size + size:
                fail("truncated frame (q-table entries)")
            scan.q_row.append(len(scan.frame) - 1)
            scan.q_n.append(n)
            scan.q_at.append((base + offset + Q_COUNT.size, n, index_dtype, visits_dtype))
            offset += Q_COUNT.size + size
        if flags & HAS_PIGGYBACK:
            if offset >= len(data):
                fail("truncated frame (piggyback count missing)")
            count += data[offset]
            offset += 1
            if count == 1:
                fail("piggyback flag set but no piggybacked message")
        k += 1
    if offset != len(data):
        fail(f"{len(data) - offset} trailing bytes after the frame")


def _q_column(buf: bytes, scan: _Scan, column: int) -> np.ndarray:
    """Concatenated Q-table index (0), value (1) or visits (2) arrays of all scanned records."""
    parts = []
    for at, n, index_dtype, visits_dtype in scan.q_at:
        width = np.dtype(index_dtype).itemsize
        if column == 0:
            parts.append(np.frombuffer(buf, index_dtype, n, at).astype(np.int64))
        elif column == 1:
            parts.append(np.frombuffer(buf, "<f4", n, at + n * width).astype(np.float64))
        else:
            parts.append(np.frombuffer(buf, visits_dtype, n, at + n * (width + 4)).astype(np.int64))
    if not parts:
        return np.zeros(0, np.float64 if column == 1 else np.int64)
    return np.concatenate(parts)
