"""The fast wire path reads exactly what the reference codec writes, and rejects bad bytes."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cosim.message_batch import RECORD_DTYPE
from cosim.messages import AwarenessMessage, RoadCode, SparseQTable, decode, encode
from cosim.wire import FrameParser, parse, plain_frames


def _message(sender: int, ts: int, reward: float, piggyback=(), q=None) -> AwarenessMessage:
    return AwarenessMessage(sender, ts, 1.5, -2.0, 12.0, 0.5, 90.0, 2.5, reward, 0.3, 0.9, RoadCode.RAMP,
                            q_table=q, piggyback=tuple(piggyback))


@given(st.lists(st.tuples(st.integers(0, 2**32 - 1), st.integers(0, 2**62), st.floats(-1, 1)), min_size=1,
                max_size=5))
@settings(max_examples=50, deadline=None)
def test_parse_matches_the_reference_decoder(rows):
    head, *inner = [_message(s, t, r) for s, t, r in rows]
    frame = encode(AwarenessMessage(**{**head.__dict__, "piggyback": tuple(inner)}))
    parsed = parse(frame)
    expected = decode(frame)
    assert parsed.records["sender_id"].tolist() == [expected.sender_id] + [m.sender_id for m in expected.piggyback]
    assert parsed.records["timestamp_ns"].tolist() == [expected.timestamp_ns] + [
        m.timestamp_ns for m in expected.piggyback]
    assert parsed.records["reward"].tolist() == [expected.reward] + [m.reward for m in expected.piggyback]
    assert parsed.relayed.tolist() == [False] + [True] * len(inner)


def test_plain_frames_are_the_reference_encoding():
    msg = _message(7, 123, 0.25)
    rec = parse(encode(msg)).records.copy()
    assert plain_frames(rec) == [encode(msg)]


def test_q_table_frames_take_the_reference_path():
    q = SparseQTable(np.array([3, 9]), np.array([0.5, -1.0]), np.array([4, 1]))
    parsed = parse(encode(_message(1, 5, 0.0, q=q)))
    assert parsed.q is not None and parsed.q.index.tolist() == [3, 9] and parsed.q.visits.tolist() == [4, 1]


@pytest.mark.parametrize("mutate", [
    lambda b: b[:-1], lambda b: b"\x02" + b[1:], lambda b: b + b"\x00", lambda b: b[:1] + b"\x08" + b[2:],
])
def test_malformed_frames_raise(mutate):
    with pytest.raises(ValueError):
        parse(mutate(encode(_message(1, 2, 0.0))))


def test_parser_memo_returns_the_same_records_and_many_concatenates():
    parser = FrameParser(max_entries=2)
    a, b = encode(_message(1, 10, 0.1)), encode(_message(2, 20, 0.2, piggyback=[_message(3, 5, 0.3)]))
    first = parser(a)
    assert parser(a).records.tobytes() == first.records.tobytes() == parse(a).records.tobytes()
    parsed, sizes = parser.many([a, b, a])
    assert sizes.tolist() == [1, 2, 1]
    assert parsed.records["sender_id"].tolist() == [1, 2, 3, 1]
    assert parsed.relayed.tolist() == [False, False, True, False]
    assert parsed.records.dtype == RECORD_DTYPE


def test_parser_decodes_uncached_q_table_frames_together_as_one_by_one():
    q1 = SparseQTable(np.array([3, 9]), np.array([0.5, -1.0]), np.array([4, 1]))
    q2 = SparseQTable(np.array([70000]), np.array([2.0]), np.array([1]))
    frames = [encode(_message(1, 5, 0.0, q=q1)), encode(_message(2, 20, 0.2, piggyback=[_message(3, 5, 0.3)])),
              encode(_message(4, 6, 0.1, q=q2)), encode(_message(1, 5, 0.0, q=q1))]
    parsed, sizes = FrameParser().many(frames)
    singles = [parse(f) for f in frames]
    assert sizes.tolist() == [s.records.size for s in singles]
    assert parsed.records.tobytes() == b"".join(s.records.tobytes() for s in singles)
    assert parsed.q is not None
    rows = np.repeat(np.arange(len(frames)), sizes)[parsed.q.row]
    assert rows.tolist() == [0, 0, 2, 3, 3]
    assert parsed.q.index.tolist() == [3, 9, 70000, 3, 9] and parsed.q.visits.tolist() == [4, 1, 1, 4, 1]
    assert parsed.q.value.tolist() == [0.5, -1.0, 2.0, 0.5, -1.0]


def test_parser_memo_overflow_keeps_the_batch_it_is_parsing():
    parser = FrameParser(max_entries=2)
    frames = [encode(_message(i, 10 * i, 0.1)) for i in range(1, 4)]
    parser.many(frames[:2])
    parsed, _ = parser.many(frames[1:])  # one cached, one new: the memo must be emptied, not the batch lost
    assert parsed.records["sender_id"].tolist() == [2, 3]
