"""The relays' queues: one newest message per sender, in the order senders entered, fresh and capped."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from cosim.awareness import MESSAGE, Frames, QTables
from cosim.codec import decode, encode
from cosim.relaying import RelayQueues
from radios.ieee80211p.constants import MAX_PAYLOAD_BYTES


def _rows(senders: list[int], timestamps: list[int]) -> np.ndarray:
    rows = np.zeros(len(senders), MESSAGE)
    rows["sender_id"] = senders
    rows["timestamp_ns"] = timestamps
    rows["speed_m_s"] = np.arange(len(senders), dtype=float)  # tells the copies of one sender apart
    return rows


def _sizes(own: Frames) -> np.ndarray:
    return np.array([len(frame) for frame in encode(own)])


def _queues(cap: int = 8, max_payload_bytes: int | None = None) -> RelayQueues:
    queues = RelayQueues(freshness_ns=1000, max_messages=cap, max_payload_bytes=max_payload_bytes)
    queues.grow(6)
    for relay in (0, 1):
        queues.open(relay)
    return queues


def test_a_frame_carries_each_senders_newest_message_in_the_order_its_sender_entered_the_queue() -> None:
    queues = _queues()
    queues.put(np.array([0, 0, 1]), np.array([4, 2, 3]), np.array([100, 110, 120]), _rows([4, 2, 3], [100, 110, 120]))
    queues.put(np.array([0, 0]), np.array([5, 4]), np.array([130, 140]), _rows([5, 4], [130, 140]))
    own = Frames.own(_rows([0, 1, 9], [150, 150, 150]))
    piggybacks = queues.piggybacks(own, np.array([0, 1, 2]), np.array([150, 150, 150]), _sizes(own),
                                  np.array([0, 1]))
    assert sorted(piggybacks) == [0, 1]
    carried = piggybacks[0]
    assert carried.senders.tolist() == [4, 2, 5]  # 4 superseded by its newer message, in its first place
    assert carried.timestamps.tolist() == [140, 110, 130]
    frame = decode([carried.payload])
    assert frame.rows["sender_id"].tolist() == [0, 4, 2, 5] and frame.relayed.tolist() == [False, True, True, True]
    assert frame.rows["speed_m_s"].tolist()[1] == 1.0  # the newer copy's row
    assert piggybacks[1].senders.tolist() == [3]
    assert (queues.counts.queued, queues.counts.superseded) == (5, 1)


def test_stale_and_over_cap_messages_are_dropped_at_the_send_and_the_queue_empties() -> None:
    queues = _queues(cap=1)
    timestamps = [100, 2000, 2100]
    queues.put(np.array([0, 0, 0]), np.array([2, 3, 4]), np.array(timestamps), _rows([2, 3, 4], timestamps))
    own = Frames.own(_rows([0], [2500]))
    carried = queues.piggybacks(own, np.array([0]), np.array([2500]), _sizes(own), np.array([0]))[0]
    assert (carried.senders.tolist(), carried.stale, carried.over_cap) == ([3], 1, 1)
    forwarded = np.zeros(6, dtype=np.int64)
    assert queues.forward(0, b"own", carried, forwarded) == carried.payload
    assert forwarded.tolist() == [0, 0, 0, 2000, 0, 0]
    assert queues.pending() == 0 and queues.forwarded == 1
    assert (queues.counts.stale, queues.counts.over_cap) == (1, 1)
    assert queues.piggybacks(own, np.array([0]), np.array([2600]), _sizes(own), np.array([0])) == {}


def test_a_relay_whose_every_message_is_stale_sends_its_own_frame() -> None:
    queues = _queues()
    queues.put(np.array([1]), np.array([2]), np.array([100]), _rows([2], [100]))
    own = Frames.own(_rows([1], [5000]))
    carried = queues.piggybacks(own, np.array([1]), np.array([5000]), _sizes(own), np.array([0]))[0]
    assert carried.payload is None and carried.stale == 1 and carried.senders.size == 0
    assert queues.forward(1, b"own", carried, np.zeros(6, dtype=np.int64)) == b"own"
    assert queues.pending() == 0


def test_a_relay_piggybacks_only_what_fits_beside_its_own_q_table_in_one_80211p_frame() -> None:
    queues = _queues(cap=32, max_payload_bytes=MAX_PAYLOAD_BYTES)
    senders = list(range(2, 6))
    queues.put(np.zeros(4, dtype=np.int64), np.array(senders), np.full(4, 100), _rows(senders, [100] * 4))
    n = 256  # `qtable_max_entries`: 51 + 4 + 256 x 8 = 2103 bytes of its own, room for 3 records of 50
    q = QTables(np.zeros(n, dtype=np.int64), np.arange(n), np.ones(n, np.float32), np.ones(n, np.int64))
    own = Frames.own(_rows([0], [150]), q)
    carried = queues.piggybacks(own, np.array([0]), np.array([150]), _sizes(own), np.array([0]))[0]
    assert (carried.senders.tolist(), carried.over_cap) == ([2, 3, 4], 1)
    assert len(carried.payload) <= MAX_PAYLOAD_BYTES < len(carried.payload) + 50
    assert decode([carried.payload]).q.row.size == n  # its own Q-table travels whole
    plain = Frames.own(_rows([0], [150]))
    assert queues.piggybacks(plain, np.array([0]), np.array([150]), _sizes(plain), np.array([0]))[0].over_cap == 0


@given(st.lists(st.tuples(st.integers(0, 1), st.integers(2, 4), st.integers(0, 9)), min_size=1, max_size=12),
       st.lists(st.tuples(st.integers(0, 1), st.integers(2, 4), st.integers(0, 9)), min_size=1, max_size=12))
@settings(max_examples=100, deadline=None)
def test_put_keeps_each_senders_last_message_at_its_first_place_against_a_plain_loop(first, second):
    queues = _queues()
    queued: dict[tuple[int, int], list[int]] = {}  # (relay, sender) -> [entered, timestamp, speed]
    count = superseded = 0
    for batch in (first, second):
        relay, sender, ts = (np.array([e[i] for e in batch]) for i in range(3))
        rows = _rows(sender.tolist(), ts.tolist())
        queues.put(relay, sender, ts, rows)
        for j, (r, s, t) in enumerate(batch):
            if (r, s) in queued:
                superseded += 1
                queued[r, s][1:] = [t, j]
            else:
                queued[r, s] = [count + j, t, j]
        count += len(batch)
    for (r, s), (entered, t, j) in queued.items():
        assert (queues.entered[r, s], queues.timestamp_ns[r, s], queues.rows[r, s]["speed_m_s"]) == (entered, t, j)
    assert queues.pending() == len(queued)
    assert (queues.counts.queued, queues.counts.superseded) == (count, superseded)
    assert (queues._latest == -1).all()
