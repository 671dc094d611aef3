"""Awareness-message codec: sizes, exact round trips, piggyback rules, batch path, bad bytes."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cosim.message_batch import MessageBatch, decode_many, encode_many
from cosim.messages import (
    HAS_PIGGYBACK,
    PLAIN_FRAME_SIZE,
    AwarenessMessage,
    RoadCode,
    SparseQTable,
    decode,
    encode,
)


def message(sender: int = 7, t_ns: int = 1_500_000_000, q: SparseQTable | None = None,
            piggyback: tuple[AwarenessMessage, ...] = (), **over: float) -> AwarenessMessage:
    values = dict(x_m=1234.5, y_m=-7.25, speed_m_s=19.5, accel_m_s2=-1.5, heading_deg=87.0,
                  headway_s=2.75, reward=0.375, learning_rate=0.25, discount_factor=0.9)
    values.update(over)
    return AwarenessMessage(sender, t_ns, road=RoadCode.RAMP, q_table=q, piggyback=piggyback, **values)


def table(n: int, index_step: int = 1, visits: int = 3) -> SparseQTable:
    return SparseQTable(np.arange(n) * index_step, np.linspace(-1, 1, n), np.full(n, visits))


# --- sizes ----------------------------------------------------------------------------------------

def test_plain_message_is_51_bytes_and_q_table_costs_8_bytes_per_entry() -> None:
    assert len(encode(message())) == PLAIN_FRAME_SIZE == 51
    assert len(encode(message(q=table(0)))) == 51 + 4
    assert len(encode(message(q=table(500)))) == 51 + 4 + 500 * 8 == 4055
    sizes = [len(encode(message(q=table(n)))) for n in (1, 10, 100)]
    assert sizes == [51 + 4 + 8 * n for n in (1, 10, 100)]


def test_wide_fields_only_when_needed() -> None:
    assert len(encode(message(q=table(10, index_step=10_000)))) == 51 + 4 + 10 * (4 + 4 + 2)
    assert len(encode(message(q=table(10, visits=70_000)))) == 51 + 4 + 10 * (2 + 4 + 4)


def test_piggyback_adds_a_count_byte_and_the_records() -> None:
    inner = message(sender=1)
    assert len(encode(message(piggyback=(inner, inner)))) == 51 + 1 + 2 * 50


# --- exact round trips ----------------------------------------------------------------------------

def test_round_trip_exact_with_float32_quantisation_and_int64_time() -> None:
    msg = message(t_ns=2**62 + 1, x_m=0.1, headway_s=float("inf"))
    assert msg.x_m == float(np.float32(0.1))  # quantised once, on construction
    back = decode(encode(msg))
    assert back == msg
    assert back.timestamp_ns == 2**62 + 1
    assert back.headway_s == float("inf")
    assert back.road is RoadCode.RAMP


def test_piggybacked_messages_keep_their_sender_and_timestamp() -> None:
    relayed = (message(sender=101, t_ns=5, q=table(3)), message(sender=102, t_ns=9))
    frame = message(sender=1, t_ns=1000, piggyback=relayed)
    back = decode(encode(frame))
    assert back == frame
    assert [(m.sender_id, m.timestamp_ns) for m in back.piggyback] == [(101, 5), (102, 9)]
    assert back.piggyback[0].q_table == table(3)
    assert back.without_piggyback().piggyback == ()


def test_nesting_deeper_than_one_level_rejected() -> None:
    inner = message(sender=2, piggyback=(message(sender=3),))
    with pytest.raises(ValueError, match="deeper than one level"):
        message(piggyback=(inner,))
    data = bytearray(encode(message(piggyback=(message(sender=2),))))
    data[1 + 50 + 1] |= HAS_PIGGYBACK  # the piggybacked record claims a piggyback of its own
    with pytest.raises(ValueError, match="deeper than one level"):
        decode(bytes(data))
    with pytest.raises(ValueError, match="deeper than one level"):
        decode_many([bytes(data)])


finite32 = st.floats(width=32, allow_nan=False, allow_infinity=False)


@st.composite
def q_tables(draw: st.DrawFn) -> SparseQTable | None:
    if not draw(st.booleans()):
        return None
    high = draw(st.sampled_from([100, 70_000]))
    index = sorted(draw(st.sets(st.integers(0, high), max_size=20)))
    values = draw(st.lists(finite32, min_size=len(index), max_size=len(index)))
    visits = draw(st.lists(st.integers(0, draw(st.sampled_from([9, 2**32 - 1]))),
                           min_size=len(index), max_size=len(index)))
    return SparseQTable(np.array(index, dtype=np.int64), np.array(values), np.array(visits, dtype=np.int64))


@st.composite
def plain_messages(draw: st.DrawFn) -> AwarenessMessage:
    return AwarenessMessage(
        draw(st.integers(0, 2**32 - 1)), draw(st.integers(0, 2**63 - 1)),
        *draw(st.tuples(*[finite32] * 5)),
        draw(finite32 | st.just(float("inf"))),
        *draw(st.tuples(*[finite32] * 3)),
        road=draw(st.sampled_from(list(RoadCode))), q_table=draw(q_tables()),
    )


@st.composite
def frames(draw: st.DrawFn) -> AwarenessMessage:
    head = draw(plain_messages())
    inner = draw(st.lists(plain_messages(), max_size=3))
    return AwarenessMessage(**{**head.__dict__, "piggyback": tuple(inner)})


@settings(max_examples=200, deadline=None)
@given(frames())
def test_codec_round_trips(msg: AwarenessMessage) -> None:
    data = encode(msg)
    assert decode(data) == msg
    assert encode(decode(data)) == data


@settings(max_examples=60, deadline=None)
@given(st.lists(frames(), max_size=6))
def test_batch_path_matches_single_codec(msgs: list[AwarenessMessage]) -> None:
    batch = MessageBatch.from_messages(msgs)
    encoded = encode_many(batch)
    assert encoded == [encode(m) for m in msgs]
    decoded = decode_many(encoded)
    assert decoded.to_messages() == msgs
    assert decoded.n_frames == len(msgs)
    assert decoded.n_rows == sum(1 + len(m.piggyback) for m in msgs)
    expected_relayed = [r for m in msgs for r in [False] + [True] * len(m.piggyback)]
    np.testing.assert_array_equal(decoded.relayed, expected_relayed)


def test_batch_from_fleet_columns_equals_per_message_encoding() -> None:
    n = 4
    rng = np.random.default_rng(0)
    cols = {name: rng.normal(size=n) * 10 for name in
            ("x_m", "y_m", "speed_m_s", "accel_m_s2", "heading_deg", "headway_s", "reward",
             "learning_rate", "discount_factor")}
    cols["headway_s"][1] = np.inf
    q_row = np.array([0, 0, 2])
    batch = MessageBatch.from_columns(
        sender_id=np.arange(10, 14), timestamp_ns=123, road=RoadCode.AFTER_MERGE, q_row=q_row,
        q_index=np.array([3, 8, 1]), q_value=np.array([0.5, 1.0, 2.0]), q_visits=np.array([1, 2, 3]), **cols)
    msgs = batch.to_messages()
    assert [m.q_table is not None for m in msgs] == [True, False, True, False]
    assert msgs[0].q_table == SparseQTable(np.array([3, 8]), np.array([0.5, 1.0]), np.array([1, 2]))
    assert msgs[1].headway_s == np.inf and msgs[3].sender_id == 13 and msgs[2].timestamp_ns == 123
    assert encode_many(batch) == [encode(m) for m in msgs]
    plain = MessageBatch.from_columns(sender_id=np.arange(n), timestamp_ns=np.arange(n), road=0, **cols)
    assert [len(b) for b in encode_many(plain)] == [51] * n
    assert decode_many(encode_many(plain)).to_messages() == plain.to_messages()


# --- bad input ------------------------------------------------------------------------------------

def test_every_truncation_and_any_trailing_byte_rejected() -> None:
    data = encode(message(q=table(5), piggyback=(message(sender=3, q=table(2)),)))
    for cut in range(len(data)):
        with pytest.raises(ValueError):
            decode(data[:cut])
        with pytest.raises(ValueError):
            decode_many([data[:cut]])
    with pytest.raises(ValueError, match="trailing"):
        decode(data + b"\x00")
    with pytest.raises(ValueError, match="trailing"):
        decode_many([encode(message()), data + b"\x00"])


def test_bad_version_road_nan_and_non_canonical_widths_rejected() -> None:
    good = encode(message(q=table(2)))
    with pytest.raises(ValueError, match="version"):
        decode(b"\x02" + good[1:])
    with pytest.raises(ValueError, match="version"):
        decode_many([b"\x02" + encode(message())[1:]])
    bad_road = good[:50] + b"\x07" + good[51:]
    with pytest.raises(ValueError, match="road"):
        decode(bad_road)
    with pytest.raises(ValueError, match="road"):
        decode_many([bad_road])
    nan_x = good[:14] + struct.pack("<f", float("nan")) + good[18:]
    with pytest.raises(ValueError, match="x_m"):
        decode(nan_x)
    with pytest.raises(ValueError, match="x_m"):
        decode_many([nan_x])
    wide = bytearray(encode(message(q=table(2, index_step=70_000))))
    wide[55:63] = struct.pack("<II", 0, 1)  # small indices sent in 32 bits: a second encoding
    with pytest.raises(ValueError, match="non-canonical"):
        decode(bytes(wide))
    with pytest.raises(ValueError, match="non-canonical"):
        decode_many([bytes(wide)])
    unsorted = bytearray(good)
    unsorted[55:59] = struct.pack("<HH", 1, 0)
    with pytest.raises(ValueError, match="increasing"):
        decode(bytes(unsorted))
    with pytest.raises(ValueError, match="increasing"):
        decode_many([bytes(unsorted)])
    with pytest.raises(ValueError, match="bytes"):
        decode("not bytes")  # type: ignore[arg-type]


VALID = encode(message(q=table(3), piggyback=(message(sender=3),)))


@st.composite
def mutated(draw: st.DrawFn) -> bytes:
    """A valid frame with one byte overwritten: sometimes still valid, often not."""
    at = draw(st.integers(0, len(VALID) - 1))
    return VALID[:at] + bytes([draw(st.integers(0, 255))]) + VALID[at + 1:]


@settings(max_examples=400, deadline=None)
@given(st.binary(max_size=200) | st.builds(lambda b: b"\x01" + b, st.binary(min_size=50, max_size=80))
       | mutated())
def test_garbage_is_rejected_or_decodes_canonically(data: bytes) -> None:
    try:
        msg = decode(data)
    except ValueError:
        with pytest.raises(ValueError):
            decode_many([data])
        return
    assert encode(msg) == data
    assert decode_many([data]).to_messages() == [msg]


def test_invalid_message_fields_rejected() -> None:
    with pytest.raises(ValueError, match="sender_id"):
        message(sender=-1)
    with pytest.raises(ValueError, match="timestamp_ns"):
        message(t_ns=2**63)
    with pytest.raises(ValueError, match="reward"):
        message(reward=float("nan"))
    with pytest.raises(ValueError, match="speed_m_s"):
        message(speed_m_s=1e39)  # overflows float32
    with pytest.raises(ValueError, match="headway_s"):
        message(headway_s=float("-inf"))
    with pytest.raises(ValueError, match="increasing"):
        SparseQTable(np.array([2, 1]), np.zeros(2), np.ones(2, int))
    with pytest.raises(ValueError, match="same length"):
        SparseQTable(np.array([1]), np.zeros(2), np.ones(1, int))
    with pytest.raises(ValueError, match="road"):
        AwarenessMessage(1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, road=5)  # type: ignore[arg-type]


def test_batch_path_reachable_from_the_messages_module() -> None:
    from cosim import messages

    assert messages.encode_many is encode_many and messages.decode_many is decode_many
    assert messages.MessageBatch is MessageBatch
    with pytest.raises(AttributeError):
        _ = messages.no_such_name
