"""The awareness codec against a per-message reference written from the format's documentation (struct)."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cosim.awareness import FLOAT_FIELDS, MESSAGE, Frames, QTables, RoadCode
from cosim.codec import HAS_PIGGYBACK, PLAIN_FRAME_SIZE, decode, encode, unpiggyback

# --- the reference: one message at a time, straight from the documented layout -------------------

Message = tuple  # (sender, timestamp_ns, 9 floats, road, q: tuple of (index, value, visits) or None)


def reference_encode(head: Message, relayed: list[Message]) -> bytes:
    def record(m: Message, extra: int) -> bytes:
        q = m[12]
        wide_index = q is not None and any(i > 0xFFFF for i, _, _ in q)
        wide_visits = q is not None and any(v > 0xFFFF for _, _, v in q)
        flags = extra | (q is not None) | (2 if wide_index else 0) | (4 if wide_visits else 0)
        out = struct.pack("<BIq9fB", flags, *m[:12])
        if q is not None:
            out += struct.pack("<I", len(q))
            out += b"".join(struct.pack("<I" if wide_index else "<H", i) for i, _, _ in q)
            out += b"".join(struct.pack("<f", v) for _, v, _ in q)
            out += b"".join(struct.pack("<I" if wide_visits else "<H", n) for _, _, n in q)
        return out

    frame = b"\x01" + record(head, HAS_PIGGYBACK if relayed else 0)
    if relayed:
        frame += bytes([len(relayed)]) + b"".join(record(m, 0) for m in relayed)
    return frame


def as_frames(frames: list[tuple[Message, list[Message]]]) -> Frames:
    messages = [m for head, relayed in frames for m in [head, *relayed]]
    rows = np.array([m[:12] for m in messages], dtype=MESSAGE)
    relayed = np.array([r for _, inner in frames for r in [False] + [True] * len(inner)])
    q = [(k, e) for k, m in enumerate(messages) if m[12] is not None for e in m[12]]
    if not any(m[12] is not None for m in messages):
        return Frames(rows, relayed)
    entries = QTables(np.array([k for k, _ in q], np.int64), np.array([e[0] for _, e in q], np.int64),
                      np.array([e[1] for _, e in q]), np.array([e[2] for _, e in q], np.int64))
    return Frames(rows, relayed, entries)


finite32 = st.floats(width=32, allow_nan=False, allow_infinity=False)


@st.composite
def q_tables(draw: st.DrawFn) -> tuple | None:
    if not draw(st.booleans()):
        return None
    index = sorted(draw(st.sets(st.integers(0, draw(st.sampled_from([100, 70_000]))), min_size=1, max_size=12)))
    return tuple((i, draw(finite32), draw(st.integers(0, draw(st.sampled_from([9, 2**32 - 1]))))) for i in index)


@st.composite
def messages(draw: st.DrawFn, q: bool = True) -> Message:
    floats = draw(st.tuples(*[finite32] * 9))
    floats = (*floats[:5], draw(st.just(np.inf) | st.just(floats[5])), *floats[6:])
    return (draw(st.integers(0, 2**32 - 1)), draw(st.integers(0, 2**63 - 1)), *floats,
            int(draw(st.sampled_from(list(RoadCode)))), draw(q_tables()) if q else None)


frame_lists = st.lists(st.tuples(messages(), st.lists(messages(q=False), max_size=3)), min_size=1, max_size=5)


@settings(max_examples=150, deadline=None)
@given(frame_lists)
def test_encode_is_the_documented_layout_and_decode_gives_the_rows_back(frames):
    batch = as_frames(frames)
    payloads = encode(batch)
    assert payloads == [reference_encode(head, relayed) for head, relayed in frames]
    back = decode(payloads, {})
    assert back.rows.tobytes() == batch.rows.tobytes()
    np.testing.assert_array_equal(back.relayed, batch.relayed)
    if batch.q is None:
        assert back.q is None
    else:
        for got, want in zip(back.q, batch.q, strict=True):
            np.testing.assert_array_equal(got, np.asarray(want).astype(got.dtype))
    assert encode(back) == payloads


@settings(max_examples=100, deadline=None)
@given(st.tuples(messages(), st.lists(messages(q=False), max_size=4)))
def test_unpiggyback_cuts_a_frame_into_its_heads_frame_and_one_plain_frame_per_relayed_record(frame):
    head, relayed = frame
    own, rows, pieces = unpiggyback(reference_encode(head, relayed))
    assert own == reference_encode(head, [])
    assert pieces == [reference_encode(m, []) for m in relayed]
    assert rows.tobytes() == np.array([m[:12] for m in relayed], dtype=MESSAGE).tobytes()


def _plain(sender: int = 7, **over: float) -> Message:
    values = dict(zip(FLOAT_FIELDS, (1234.5, -7.25, 19.5, -1.5, 87.0, 2.75, 0.375, 0.25, 0.9), strict=True))
    values.update(over)
    return (sender, 1_500_000_000, *values.values(), int(RoadCode.RAMP), None)


def test_sizes_plain_51_q_entry_8_wide_12_piggyback_50_each():
    q = tuple((i, 0.5, 3) for i in range(500))
    assert [len(p) for p in encode(as_frames([(_plain(), []), ((*_plain()[:12], q), [])]))] == [51, 51 + 4 + 4000]
    wide = tuple((i * 70_000, 0.5, 3) for i in range(10))
    assert len(encode(as_frames([((*_plain()[:12], wide), [])]))[0]) == 51 + 4 + 10 * 10
    assert len(encode(as_frames([(_plain(), [_plain(1), _plain(2)])]))[0]) == PLAIN_FRAME_SIZE + 1 + 2 * 50


def test_the_memo_parses_each_payload_once_and_keeps_nothing_of_a_bad_batch():
    good = encode(as_frames([(_plain(1), []), (_plain(2), [_plain(3)])]))
    memo: dict = {}
    first = decode([good[0], good[1], good[0]], memo)
    assert set(memo) == set(good)
    assert first.rows["sender_id"].tolist() == [1, 2, 3, 1]
    assert first.relayed.tolist() == [False, False, True, False]
    bad = good[0][:14] + struct.pack("<f", float("nan")) + good[0][18:]  # x_m
    with pytest.raises(ValueError, match="x_m"):
        decode([bad], memo)
    assert bad not in memo


def test_every_truncation_trailing_byte_and_bad_field_rejected():
    q = ((1, 0.5, 2), (3, 1.0, 4))
    data = encode(as_frames([((*_plain()[:12], q), [_plain(3)])]))[0]
    for cut in range(len(data)):
        with pytest.raises(ValueError):
            decode([data[:cut]])
    with pytest.raises(ValueError, match=r"trailing|piggybacked"):
        decode([data + b"\x00"])
    plain = encode(as_frames([(_plain(), [])]))[0]
    for bad, why in ((b"\x02" + plain[1:], "version"), (plain[:50] + b"\x07", "road"),
                     (plain + b"\x00", "trailing"), (plain[:1] + b"\x10" + plain[2:], "flags")):
        with pytest.raises(ValueError, match=why):
            decode([bad])
    with_q = encode(as_frames([((*_plain()[:12], q), [])]))[0]
    unsorted = with_q[:55] + struct.pack("<HH", 3, 1) + with_q[59:]
    with pytest.raises(ValueError, match="increasing"):
        decode([unsorted])
    wide = bytearray(encode(as_frames([((*_plain()[:12], ((1, 0.5, 2), (70000, 1.0, 4))), [])]))[0])
    wide[55:63] = struct.pack("<II", 0, 1)  # small indices in 32 bits: a second encoding of the same frame
    with pytest.raises(ValueError, match="non-canonical"):
        decode([bytes(wide)])
    nested = bytearray(encode(as_frames([(_plain(), [_plain(2)])]))[0])
    nested[PLAIN_FRAME_SIZE + 1] = HAS_PIGGYBACK  # the piggybacked record claims piggybacks of its own
    with pytest.raises(ValueError, match="piggybacked"):
        decode([bytes(nested)])


def test_encode_refuses_frames_outside_the_format():
    relayed_q = as_frames([(_plain(), [(*_plain(2)[:12], ((1, 0.5, 2),))])])
    with pytest.raises(ValueError, match="without Q-tables"):
        encode(relayed_q)


VALID = encode(as_frames([((*_plain()[:12], ((1, 0.5, 2), (9, -1.0, 1))), [_plain(3)])]))[0]


@st.composite
def mutated(draw: st.DrawFn) -> bytes:
    """A valid frame with one byte overwritten: sometimes still valid, often not."""
    at = draw(st.integers(0, len(VALID) - 1))
    return VALID[:at] + bytes([draw(st.integers(0, 255))]) + VALID[at + 1:]


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=200) | st.builds(lambda b: b"\x01" + b, st.binary(min_size=50, max_size=80)) | mutated())
def test_garbage_is_rejected_or_decodes_canonically(data: bytes):
    try:
        frames = decode([data])
    except ValueError:
        return
    assert encode(frames) == [data]
