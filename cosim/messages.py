"""Awareness messages and their compact binary codec (the encoded length is what the radios send).

Wire format, version 1, little-endian. A frame is::

    version u8 | record | [count u8 | count x record]      (the bracket iff flags & HAS_PIGGYBACK)

and a record is::

    flags u8 | sender_id u32 | timestamp_ns i64 | 9 x f32 | road u8 | [q-table]   (50 B + q-table)
    q-table: n u32 | n x index (u16, or u32 if flags & Q_INDEX_32) | n x value f32
             | n x visits (u16, or u32 if flags & Q_VISITS_32)

The nine f32 are x_m, y_m, speed_m_s, accel_m_s2, heading_deg, headway_s, reward, learning_rate,
discount_factor. A plain frame is 51 bytes; a q-table adds 4 + 8 bytes per entry (12 with wide
fields). Widths are always the narrowest that fits, so every valid frame has one encoding.

Floats travel as float32 (positions keep ~0.5 mm at 5 km, far below what the learner bins): the
message rounds its floats to float32 on construction, so decode(encode(m)) == m exactly; the
timestamp is an exact int64 of nanoseconds. Piggybacked messages (relaying by dual-radio vehicles)
keep their own sender and timestamp and may not carry piggybacks themselves.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, fields
from enum import IntEnum

import numpy as np

WIRE_VERSION = 1
HAS_Q = 0x01
Q_INDEX_32 = 0x02
Q_VISITS_32 = 0x04
HAS_PIGGYBACK = 0x08
RECORD_FLAGS = HAS_Q | Q_INDEX_32 | Q_VISITS_32
MAX_PIGGYBACK = 255
U16_MAX = 0xFFFF
U32_MAX = 0xFFFF_FFFF
INT64_MAX = 2**63 - 1

FLOAT_FIELDS = ("x_m", "y_m", "speed_m_s", "accel_m_s2", "heading_deg", "headway_s", "reward",
                "learning_rate", "discount_factor")
RECORD = struct.Struct("<BIq9fB")  # flags, sender, timestamp, floats, road
RECORD_SIZE = RECORD.size  # 50
PLAIN_FRAME_SIZE = 1 + RECORD_SIZE  # 51
Q_COUNT = struct.Struct("<I")


class RoadCode(IntEnum):
    """Where the sender drives, relative to the merge."""

    HIGHWAY_BEFORE_MERGE = 0
    RAMP = 1
    AFTER_MERGE = 2


@dataclass(frozen=True, eq=False)
class SparseQTable:
    """The visited entries of a Q-table: flat index (state * n_actions + action), value, visit count."""

    index: np.ndarray  # uint32, strictly increasing
    value: np.ndarray  # float32, finite
    visits: np.ndarray  # uint32

    def __post_init__(self) -> None:
        index = _read_only(self.index, np.uint32, "index", 0, U32_MAX)
        visits = _read_only(self.visits, np.uint32, "visits", 0, U32_MAX)
        value = np.asarray(self.value)
        if value.ndim != 1 or not np.issubdtype(value.dtype, np.number) or not np.isfinite(value).all():
            raise ValueError("SparseQTable.value must be a 1-D array of finite numbers")
        with np.errstate(over="ignore"):
            value32 = value.astype(np.float32)
        if not np.isfinite(value32).all():
            raise ValueError("SparseQTable.value overflows float32")
        value32.flags.writeable = False
        if not index.size == value32.size == visits.size:
            raise ValueError("SparseQTable: index, value and visits must have the same length")
        if (np.diff(index.astype(np.int64)) <= 0).any():
            raise ValueError("SparseQTable.index must be strictly increasing")
        object.__setattr__(self, "index", index)
        object.__setattr__(self, "value", value32)
        object.__setattr__(self, "visits", visits)

    def __len__(self) -> int:
        return int(self.index.size)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, SparseQTable):
            return NotImplemented
        return (np.array_equal(self.index, other.index) and np.array_equal(self.visits, other.visits)
                and self.value.tobytes() == other.value.tobytes())

    def __hash__(self) -> int:
        return hash((self.index.tobytes(), self.value.tobytes(), self.visits.tobytes()))

    @property
    def flags(self) -> int:
        """Record flag bits of this table: present, and the wide-field bits it needs."""
        flags = HAS_Q
        if self.index.size and int(self.index.max()) > U16_MAX:
            flags |= Q_INDEX_32
        if self.visits.size and int(self.visits.max()) > U16_MAX:
            flags |= Q_VISITS_32
        return flags


def _read_only(values: object, dtype: type, name: str, low: int, high: int) -> np.ndarray:
    a = np.asarray(values)
    if a.ndim != 1 or (a.size and not np.issubdtype(a.dtype, np.integer)):
        raise ValueError(f"SparseQTable.{name} must be a 1-D integer array")
    if a.size and (int(a.min()) < low or int(a.max()) > high):
        raise ValueError(f"SparseQTable.{name} must be in [{low}, {high}]")
    out = a.astype(dtype)
    out.flags.writeable = False
    return out


@dataclass(frozen=True)
class AwarenessMessage:
    """What a vehicle tells its neighbours every t_u (Algorithm 1, step 2)."""

    sender_id: int
    timestamp_ns: int
    x_m: float
    y_m: float
    speed_m_s: float
    accel_m_s2: float
    heading_deg: float
    headway_s: float  # +inf: no leader
    reward: float
    learning_rate: float
    discount_factor: float
    road: RoadCode
    q_table: SparseQTable | None = None
    piggyback: tuple[AwarenessMessage, ...] = ()

    def __post_init__(self) -> None:
        for name, low, high in (("sender_id", 0, U32_MAX), ("timestamp_ns", 0, INT64_MAX)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | np.integer) or not low <= v <= high:
                raise ValueError(f"AwarenessMessage.{name}={v!r}: expected an integer in [{low}, {high}]")
            object.__setattr__(self, name, int(v))
        for name in FLOAT_FIELDS:
            object.__setattr__(self, name, _float32(name, getattr(self, name)))
        try:
            object.__setattr__(self, "road", RoadCode(self.road))
        except ValueError:
            raise ValueError(f"AwarenessMessage.road={self.road!r}: expected a RoadCode") from None
        if self.q_table is not None and not isinstance(self.q_table, SparseQTable):
            raise ValueError("AwarenessMessage.q_table must be a SparseQTable or None")
        piggyback = tuple(self.piggyback)
        if len(piggyback) > MAX_PIGGYBACK:
            raise ValueError(f"AwarenessMessage: at most {MAX_PIGGYBACK} piggybacked messages")
        for inner in piggyback:
            if not isinstance(inner, AwarenessMessage):
                raise ValueError("AwarenessMessage.piggyback must hold AwarenessMessage objects")
            if inner.piggyback:
                raise ValueError("AwarenessMessage: piggybacked messages cannot carry piggybacks "
                                 "(nesting deeper than one level)")
        object.__setattr__(self, "piggyback", piggyback)

    def without_piggyback(self) -> AwarenessMessage:
        """The same message with no piggybacked messages (what a relay may forward)."""
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        return AwarenessMessage(**{**values, "piggyback": ()})


def _float32(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise ValueError(f"AwarenessMessage.{name}={value!r}: expected a number")
    v = float(value)
    with np.errstate(over="ignore"):
        v32 = float(np.float32(v))
    ok = math.isfinite(v32) or (name == "headway_s" and v == math.inf)
    if math.isnan(v) or not ok:
        accepted = "a finite float32 or +inf" if name == "headway_s" else "a finite float32"
        raise ValueError(f"AwarenessMessage.{name}={value!r}: expected {accepted}")
    return v32


# --- codec ----------------------------------------------------------------------------------------

def encode(msg: AwarenessMessage) -> bytes:
    """The frame bytes of a message (with its piggybacked messages)."""
    parts = [bytes([WIRE_VERSION]), _encode_record(msg, HAS_PIGGYBACK if msg.piggyback else 0)]
    if msg.piggyback:
        parts.append(bytes([len(msg.piggyback)]))
        parts.extend(_encode_record(inner, 0) for inner in msg.piggyback)
    return b"".join(parts)


def _encode_record(msg: AwarenessMessage, extra_flags: int) -> bytes:
    q = msg.q_table
    flags = extra_flags | (q.flags if q is not None else 0)
    head = RECORD.pack(flags, msg.sender_id, msg.timestamp_ns, *(getattr(msg, f) for f in FLOAT_FIELDS),
                       int(msg.road))
    if q is None:
        return head
    index = q.index.astype("<u4" if flags & Q_INDEX_32 else "<u2")
    visits = q.visits.astype("<u4" if flags & Q_VISITS_32 else "<u2")
    return b"".join((head, Q_COUNT.pack(len(q)), index.tobytes(), q.value.astype("<f4").tobytes(),
                     visits.tobytes()))


def decode(data: bytes) -> AwarenessMessage:
    """Parse one frame; malformed, truncated, non-canonical or over-long input raises ValueError."""
    if not isinstance(data, bytes | bytearray | memoryview):
        raise ValueError(f"decode: expected bytes, got {type(data).__name__}")
    data = bytes(data)
    if not data:
        raise ValueError("decode: empty frame")
    if data[0] != WIRE_VERSION:
        raise ValueError(f"decode: unsupported wire version {data[0]} (expected {WIRE_VERSION})")
    msg, flags, offset = _decode_record(data, 1, top_level=True)
    if flags & HAS_PIGGYBACK:
        if offset >= len(data):
            raise ValueError("decode: truncated frame (piggyback count missing)")
        count = data[offset]
        offset += 1
        if count == 0:
            raise ValueError("decode: piggyback flag set but no piggybacked message")
        inner = []
        for _ in range(count):
            m, _, offset = _decode_record(data, offset, top_level=False)
            inner.append(m)
        msg = AwarenessMessage(**{f.name: getattr(msg, f.name) for f in fields(msg)} | {"piggyback": inner})
    if offset != len(data):
        raise ValueError(f"decode: {len(data) - offset} trailing bytes after the frame")
    return msg


def _decode_record(data: bytes, offset: int, *, top_level: bool) -> tuple[AwarenessMessage, int, int]:
    if len(data) < offset + RECORD_SIZE:
        raise ValueError("decode: truncated frame (record)")
    flags, sender, timestamp, *floats, road = RECORD.unpack_from(data, offset)
    offset += RECORD_SIZE
    allowed = RECORD_FLAGS | (HAS_PIGGYBACK if top_level else 0)
    if flags & HAS_PIGGYBACK and not top_level:
        raise ValueError("decode: piggybacked message carries piggybacks (nesting deeper than one level)")
    if flags & ~allowed or (flags & (Q_INDEX_32 | Q_VISITS_32) and not flags & HAS_Q):
        raise ValueError(f"decode: invalid record flags 0x{flags:02x}")
    q_table = None
    if flags & HAS_Q:
        q_table, offset = _decode_q_table(data, offset, flags)
    try:
        msg = AwarenessMessage(sender, timestamp, *floats, road=road, q_table=q_table)
    except ValueError as exc:
        raise ValueError(f"decode: {exc}") from None
    return msg, flags, offset


def _decode_q_table(data: bytes, offset: int, flags: int) -> tuple[SparseQTable, int]:
    if len(data) < offset + Q_COUNT.size:
        raise ValueError("decode: truncated frame (q-table count)")
    (n,) = Q_COUNT.unpack_from(data, offset)
    offset += Q_COUNT.size
    index_dtype = np.dtype("<u4" if flags & Q_INDEX_32 else "<u2")
    visits_dtype = np.dtype("<u4" if flags & Q_VISITS_32 else "<u2")
    size = n * (index_dtype.itemsize + 4 + visits_dtype.itemsize)
    if len(data) < offset + size:
        raise ValueError("decode: truncated frame (q-table entries)")
    index = np.frombuffer(data, index_dtype, n, offset)
    value = np.frombuffer(data, "<f4", n, offset + n * index_dtype.itemsize)
    visits = np.frombuffer(data, visits_dtype, n, offset + n * (index_dtype.itemsize + 4))
    try:
        table = SparseQTable(index, value, visits)
    except ValueError as exc:
        raise ValueError(f"decode: {exc}") from None
    if table.flags != flags & RECORD_FLAGS:
        raise ValueError("decode: q-table field widths are not the narrowest (non-canonical frame)")
    return table, offset + size


def __getattr__(name: str) -> object:
    """The batch path (`MessageBatch`, `encode_many`, `decode_many`) lives in cosim.message_batch."""
    if name in ("MessageBatch", "encode_many", "decode_many"):
        from cosim import message_batch

        return getattr(message_batch, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
