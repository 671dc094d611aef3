"""Algorithm 2 on hand-made inputs, QAvg weighting, isolation, and grouped == naive per-vehicle loop."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cosim.awareness import MESSAGE, Frames, QTables, RoadCode
from cosim.codec import decode, encode
from cosim.fedavg import Received, average_q_tables, average_scalars, federate, freshest_per_sender
from cosim.learning_config import QLearningConfig
from cosim.qlearning import FleetQLearner
from cosim.reward import headway_reward
from cosim.state import StateSpace
from radios.config import ConfigError

OWN_R = np.array([1.0, 0.0, 0.5])
OWN_A = np.array([0.2, 0.4, 0.1])
OWN_G = np.array([0.9, 0.8, 0.99])
# Vehicle 0 hears two messages, vehicle 1 one, vehicle 2 none.
RECEIVED = Received(
    receiver=np.array([0, 1, 0]),
    reward=np.array([0.0, 1.0, 0.5]),
    learning_rate=np.array([0.5, 0.2, 0.2]),
    discount_factor=np.array([0.81, 0.9, 0.99]),
)


def test_scalars_are_the_exact_averages_of_received_and_own() -> None:
    out = federate("scalars", OWN_R, OWN_A, OWN_G, RECEIVED)
    np.testing.assert_allclose(out.reward, [(1.0 + 0.0 + 0.5) / 3, (0.0 + 1.0) / 2, 0.5], rtol=1e-15)
    np.testing.assert_allclose(out.learning_rate, [(0.2 + 0.5 + 0.2) / 3, (0.4 + 0.2) / 2, 0.1], rtol=1e-15)
    np.testing.assert_allclose(out.discount_factor, [(0.9 + 0.81 + 0.99) / 3, (0.8 + 0.9) / 2, 0.99],
                               rtol=1e-15)
    reward, alpha, gamma = out  # also a (reward, alpha, gamma) tuple
    assert reward is out.reward and alpha is out.learning_rate and gamma is out.discount_factor


def test_vehicle_without_messages_keeps_its_own_values_bit_for_bit() -> None:
    own = np.array([0.1 + 0.2, 1 / 3])  # values whose float sums would not round-trip
    out = average_scalars(own, own, own, Received(np.array([1]), np.array([0.7]), np.array([0.7]),
                                                  np.array([0.7])))
    assert out.reward[0] == own[0] and out.learning_rate[0] == own[0] and out.discount_factor[0] == own[0]
    empty = federate("scalars", OWN_R, OWN_A, OWN_G, Received.empty())
    np.testing.assert_array_equal(empty.reward, OWN_R)


def test_mode_none_ignores_messages_and_unknown_mode_is_a_config_error() -> None:
    out = federate("none", OWN_R, OWN_A, OWN_G, RECEIVED)
    np.testing.assert_array_equal(out.reward, OWN_R)
    np.testing.assert_array_equal(out.learning_rate, OWN_A)
    np.testing.assert_array_equal(out.discount_factor, OWN_G)
    with pytest.raises(ConfigError) as err:
        federate("fedprox", OWN_R, OWN_A, OWN_G, RECEIVED)
    assert err.value.field == "fedavg"


def _q_fixture() -> tuple[np.ndarray, np.ndarray]:
    # 2 receivers, 2 states x 2 actions (flat entries 0..3).
    q = np.array([[[1.0, 2.0], [3.0, 4.0]], [[5.0, 6.0], [7.0, 8.0]]])
    visits = np.array([[[2, 0], [1, 0]], [[0, 0], [0, 3]]], dtype=np.int32)
    return q, visits


def test_q_table_average_is_visit_weighted_by_hand() -> None:
    q, visits = _q_fixture()
    received = Received(
        receiver=np.array([0, 0, 1]),
        reward=np.zeros(3), learning_rate=np.zeros(3), discount_factor=np.zeros(3),
        q_message=np.array([0, 0, 1, 2, 2]),
        q_index=np.array([0, 1, 0, 0, 3]),
        q_value=np.array([4.0, 10.0, 7.0, -1.0, 0.0]),
        q_visits=np.array([1, 4, 3, 5, 1]),
    )
    visits_before = visits.copy()
    out = federate("qtable", OWN_R[:2], OWN_A[:2], OWN_G[:2], received, q=q, visits=visits)
    # Receiver 0, entry 0: own (1.0, 2 visits), (4.0, 1), (7.0, 3) -> (2 + 4 + 21) / 6 = 4.5
    assert q[0, 0, 0] == pytest.approx(4.5)
    # Receiver 0, entry 1: own never visited (weight 0): the received value alone.
    assert q[0, 0, 1] == pytest.approx(10.0)
    # Entries nobody sent keep the own value, visited or not.
    assert q[0, 1, 0] == 3.0 and q[0, 1, 1] == 4.0
    # Receiver 1: entry 0 own weight 0 -> -1.0; entry 3: (3 * 8 + 1 * 0) / 4 = 6.
    assert q[1, 0, 0] == pytest.approx(-1.0)
    assert q[1, 1, 1] == pytest.approx(6.0)
    assert q[1, 0, 1] == 6.0
    np.testing.assert_array_equal(visits, visits_before)  # own experience counts unchanged
    np.testing.assert_allclose(out.reward, [(1.0 + 0 + 0) / 3, 0.0 / 2])  # scalars averaged too


def test_q_entry_with_zero_weight_everywhere_keeps_own_value() -> None:
    q, visits = _q_fixture()
    received = Received(np.array([0]), np.zeros(1), np.zeros(1), np.zeros(1),
                        q_message=np.array([0]), q_index=np.array([1]), q_value=np.array([99.0]),
                        q_visits=np.array([0]))
    average_q_tables(q, visits, received)
    assert q[0, 0, 1] == 2.0


def test_scalars_mode_leaves_q_tables_alone() -> None:
    q, visits = _q_fixture()
    before = q.copy()
    received = Received(np.array([0]), np.zeros(1), np.zeros(1), np.zeros(1),
                        q_message=np.array([0]), q_index=np.array([0]), q_value=np.array([99.0]),
                        q_visits=np.array([5]))
    federate("scalars", OWN_R[:2], OWN_A[:2], OWN_G[:2], received, q=q, visits=visits)
    np.testing.assert_array_equal(q, before)


def test_bad_inputs_rejected() -> None:
    with pytest.raises(ValueError, match="receiver"):
        average_scalars(OWN_R, OWN_A, OWN_G, Received(np.array([3]), np.zeros(1), np.zeros(1), np.zeros(1)))
    with pytest.raises(ValueError, match="equal"):
        Received(np.array([0, 1]), np.zeros(1), np.zeros(2), np.zeros(2))
    with pytest.raises(ValueError, match="none"):
        Received(np.array([0]), np.zeros(1), np.zeros(1), np.zeros(1), q_message=np.array([0]))
    q, visits = _q_fixture()
    bad_index = Received(np.array([0]), np.zeros(1), np.zeros(1), np.zeros(1), q_message=np.array([0]),
                         q_index=np.array([4]), q_value=np.array([1.0]), q_visits=np.array([1]))
    with pytest.raises(ValueError, match="q_index"):
        average_q_tables(q, visits, bad_index)
    with pytest.raises(ValueError, match="q and visits"):
        federate("qtable", OWN_R, OWN_A, OWN_G, RECEIVED)


# --- grouped computation == naive per-vehicle loop -------------------------------------------------

@st.composite
def fleets(draw: st.DrawFn) -> tuple:
    n = draw(st.integers(1, 6))
    n_entries = draw(st.integers(1, 5))
    n_msg = draw(st.integers(0, 12))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    receiver = rng.integers(0, n, n_msg)
    own = rng.random((3, n))
    msg = rng.random((3, n_msg))
    entries_per_msg = rng.integers(0, n_entries + 1, n_msg)
    q_message = np.repeat(np.arange(n_msg), entries_per_msg)
    q_index = np.concatenate([rng.choice(n_entries, k, replace=False) for k in entries_per_msg] or
                             [np.zeros(0, dtype=np.int64)]).astype(np.int64)
    q_value = rng.normal(size=q_index.size)
    q_visits = rng.integers(0, 4, q_index.size)
    own_q = rng.normal(size=(n, n_entries))
    own_visits = rng.integers(0, 3, (n, n_entries))
    received = Received(receiver, *msg, q_message=q_message, q_index=q_index, q_value=q_value,
                        q_visits=q_visits)
    return own, received, own_q, own_visits


def naive(own: np.ndarray, rec: Received, own_q: np.ndarray, own_visits: np.ndarray) -> tuple:
    n = own.shape[1]
    scalars = own.copy()
    q = own_q.copy()
    for i in range(n):
        mine = [m for m in range(rec.receiver.size) if rec.receiver[m] == i]
        if mine:
            for k, col in enumerate((rec.reward, rec.learning_rate, rec.discount_factor)):
                scalars[k, i] = (own[k, i] + sum(col[m] for m in mine)) / (1 + len(mine))
        for e in range(own_q.shape[1]):
            num, den = own_visits[i, e] * own_q[i, e], float(own_visits[i, e])
            for j in range(rec.q_message.size):
                if rec.q_message[j] in mine and rec.q_index[j] == e:
                    num += rec.q_visits[j] * rec.q_value[j]
                    den += rec.q_visits[j]
            if den > 0:
                q[i, e] = num / den
    return scalars, q


@settings(max_examples=150, deadline=None)
@given(fleets())
def test_grouped_equals_naive_loop(fleet: tuple) -> None:
    own, received, own_q, own_visits = fleet
    q = own_q.copy()
    out = federate("qtable", *own, received, q=q, visits=own_visits)
    expected_scalars, expected_q = naive(own, received, own_q, own_visits)
    np.testing.assert_allclose(out.reward, expected_scalars[0], rtol=1e-12)
    np.testing.assert_allclose(out.learning_rate, expected_scalars[1], rtol=1e-12)
    np.testing.assert_allclose(out.discount_factor, expected_scalars[2], rtol=1e-12)
    np.testing.assert_allclose(q, expected_q, rtol=1e-12, atol=1e-12)


# --- from decoded messages, and one whole t_u step ------------------------------------------------

def _rows(*messages: tuple[int, float, float, float]) -> np.ndarray:
    rows = np.zeros(len(messages), MESSAGE)
    columns = zip(*messages, strict=True)
    for name, values in zip(("sender_id", "reward", "learning_rate", "discount_factor"), columns, strict=True):
        rows[name] = values
    rows["speed_m_s"], rows["road"] = 20.0, RoadCode.HIGHWAY_BEFORE_MERGE
    return rows


def test_received_from_decoded_frames_with_relayed_rows_and_a_stale_row_dropped() -> None:
    head, relayed, other = _rows((1, 1.0, 0.25, 0.5), (9, 0.25, 0.5, 0.75), (2, 0.5, 0.5, 0.5))
    q = QTables(np.array([0]), np.array([2]), np.array([8.0]), np.array([2]))
    first = Frames.own(np.array([head]), q).relaying(np.array([0]), np.array([relayed]), np.array([1]))
    frames = decode(encode(first) + encode(Frames.own(np.array([other]))))
    receiver_of_row = np.array([0, 0, 1])
    keep = np.array([True, True, False])  # the second frame is stale
    received = Received.from_frames(frames, receiver_of_row, keep)
    q = np.zeros((2, 2, 2))
    visits = np.zeros((2, 2, 2), dtype=np.int32)
    visits[0, 1, 0] = 2
    q[0, 1, 0] = 4.0
    out = federate("qtable", np.array([0.0, 0.0]), np.array([0.25, 0.25]), np.array([1.0, 1.0]), received,
                   q=q, visits=visits)
    # Receiver 0 heard sender 1 and, relayed, sender 9; receiver 1 only a stale frame: its own values.
    np.testing.assert_allclose(out.reward, [(0.0 + 1.0 + 0.25) / 3, 0.0])
    np.testing.assert_allclose(out.learning_rate, [(0.25 + 0.25 + 0.5) / 3, 0.25])
    np.testing.assert_allclose(out.discount_factor, [(1.0 + 0.5 + 0.75) / 3, 1.0])
    assert q[0, 1, 0] == pytest.approx((2 * 4.0 + 2 * 8.0) / 4)  # flat entry 2 = state 1, action 0
    assert (q[1] == 0.0).all()


def _fleet_run(seed: int, steps: int = 30) -> tuple[np.ndarray, np.ndarray, list[bytes]]:
    """A miniature Algorithm 1 loop over all modules, with random 'sensing' and a random radio."""
    root = np.random.SeedSequence(seed)
    world_rng, agent_rng, radio_rng = (np.random.default_rng(s) for s in root.spawn(3))
    space = StateSpace()
    learner = FleetQLearner(QLearningConfig(), space.n_states, capacity=4)
    slots = learner.add(6, agent_rng)

    def observe() -> tuple[np.ndarray, np.ndarray]:
        h = np.where(world_rng.random(6) < 0.2, np.inf, world_rng.uniform(0, 8, 6))
        s = space.index(h, world_rng.uniform(0, 20, 6), world_rng.normal(0, 2, 6),
                        world_rng.uniform(0, 8, 6), world_rng.random(6) < 0.5, world_rng.random(6) < 0.5)
        return s, h

    states, headway = observe()
    actions_log = []
    sent: list[bytes] = []
    for k in range(steps):
        actions = learner.act(slots, states, agent_rng)
        actions_log.append(actions)
        next_states, headway = observe()
        reward = headway_reward(headway)
        entries = learner.sparse_entries(slots, max_entries=50)
        rows = np.zeros(slots.size, MESSAGE)
        rows["sender_id"], rows["timestamp_ns"], rows["speed_m_s"] = slots, k * 100_000_000, 20.0
        rows["headway_s"], rows["reward"] = headway, reward
        rows["learning_rate"], rows["discount_factor"] = learner.learning_rates(slots), learner.discount_factors(slots)
        frames = encode(Frames.own(rows, QTables(entries.row, entries.index, entries.value, entries.visits)))
        sent += frames
        heard = radio_rng.random((6, 6)) < 0.5  # heard[i, j]: receiver i got sender j's frame
        np.fill_diagonal(heard, False)
        receiver, sender = np.nonzero(heard)
        received = Received.from_frames(decode([frames[j] for j in sender]), slots[receiver])
        own = np.zeros((3, learner.capacity))
        own[:, slots] = reward, learner.learning_rates(slots), learner.discount_factors(slots)
        fed = federate("qtable", *own, received, q=learner.q, visits=learner.visits)
        learner.update(slots, states, actions, fed.reward[slots], next_states, False,
                       alpha=fed.learning_rate[slots], gamma=fed.discount_factor[slots])
        states = next_states
    return np.array(actions_log), learner.q.copy(), sent


def test_same_seed_gives_identical_fleet_steps_and_bytes() -> None:
    a1, q1, b1 = _fleet_run(11)
    a2, q2, b2 = _fleet_run(11)
    _, q3, _ = _fleet_run(12)
    np.testing.assert_array_equal(a1, a2)
    np.testing.assert_array_equal(q1, q2)
    assert b1 == b2
    assert not np.array_equal(q1, q3)
    assert np.count_nonzero(q1) > 0


def test_freshest_per_sender_keeps_the_newest_fresh_copy_once() -> None:
    receiver = np.array([0, 0, 0, 1, 1, 0, 1])
    sender = np.array([5, 5, 6, 5, 5, 5, 7])
    stamp = np.array([100, 300, 200, 300, 300, 50, 10])
    keep = freshest_per_sender(receiver, sender, stamp)
    # r0/s5: newest is row 1; r0/s6: row 2; r1/s5: rows 3 and 4 tie (two paths): first row; r1/s7: row 6.
    np.testing.assert_array_equal(keep, [False, True, True, True, False, False, True])
    keep = freshest_per_sender(receiver, sender, stamp, now_ns=400, max_age_ns=250)
    np.testing.assert_array_equal(keep, [False, True, True, True, False, False, False])
    with pytest.raises(ValueError, match="now_ns"):
        freshest_per_sender(receiver, sender, stamp, max_age_ns=1)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 3), st.integers(0, 3), st.integers(0, 5)), max_size=25))
def test_freshest_per_sender_equals_naive(rows: list[tuple[int, int, int]]) -> None:
    arr = np.array(rows, dtype=np.int64).reshape(-1, 3)
    keep = freshest_per_sender(arr[:, 0], arr[:, 1], arr[:, 2], now_ns=5, max_age_ns=3)
    expected = np.zeros(len(rows), dtype=bool)
    best: dict[tuple[int, int], int] = {}
    for i, (r, s, t) in enumerate(rows):
        if 5 - t <= 3 and ((r, s) not in best or t > rows[best[(r, s)]][2]):
            best[(r, s)] = i
    expected[list(best.values())] = True
    np.testing.assert_array_equal(keep, expected)
