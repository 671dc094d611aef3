"""Fleet Q-learning: convergence on a chain, slots, parameters, overrides, export, determinism."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from cosim.awareness import QTables
from cosim.learning_config import QLearningConfig
from cosim.qlearning import FleetQLearner
from cosim.qtable_file import load_q_table, save_q_table
from radios.config import ConfigError

LEFT, STAY, RIGHT = 0, 1, 2
N_CHAIN = 5  # states 0..4, 4 is the goal


def chain_step(states: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Deterministic 5-state chain: left/stay/right, reward 1 on entering the goal (terminal)."""
    nxt = np.clip(states + actions - 1, 0, N_CHAIN - 1)
    terminal = nxt == N_CHAIN - 1
    return nxt, terminal.astype(float), terminal


def chain_q_star(gamma: float) -> np.ndarray:
    """Analytic optimal Q of the non-goal states: V*(s) = gamma**(3 - s), Q*(s, a) = r + gamma V*(s')."""
    v = np.array([gamma ** (N_CHAIN - 2 - s) for s in range(N_CHAIN - 1)] + [0.0])
    q = np.zeros((N_CHAIN - 1, 3))
    for s in range(N_CHAIN - 1):
        for a in range(3):
            nxt = min(max(s + a - 1, 0), N_CHAIN - 1)
            q[s, a] = 1.0 if nxt == N_CHAIN - 1 else gamma * v[nxt]
    return q


def visit(learner: FleetQLearner, slot: int, visits: np.ndarray) -> None:
    """Give `slot` exactly these visit counts (n_states, n_actions) through terminal updates."""
    visits = np.asarray(visits)
    for _ in range(int(visits.max())):
        for s, a in zip(*np.nonzero(visits), strict=True):
            if learner.visits[slot, s, a] < visits[s, a]:
                learner.update([slot], [s], [a], [0.0], [0], [True])


def train_chain(learner: FleetQLearner, n_agents: int, steps: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    slots = learner.add(n_agents, rng)
    states = np.zeros(n_agents, dtype=np.int64)
    for _ in range(steps):
        actions = learner.act(slots, states, rng)
        nxt, rewards, terminal = chain_step(states, actions)
        learner.update(slots, states, actions, rewards, nxt, terminal)
        states = np.where(terminal, 0, nxt)  # a new episode from the start
    return slots


def test_converges_on_chain_to_analytic_q_with_heterogeneous_gammas() -> None:
    cfg = QLearningConfig(alpha_range=(0.3, 0.6), gamma_range=(0.8, 0.95), alpha_decay_updates=math.inf,
                          epsilon_start=1.0, epsilon_end=0.3, epsilon_decay=0.999)
    learner = FleetQLearner(cfg, N_CHAIN)
    slots = train_chain(learner, n_agents=6, steps=4000, seed=1)
    gammas = learner.discount_factors(slots)
    assert gammas.min() >= 0.8 and gammas.max() <= 0.95 and np.unique(gammas).size == 6
    for slot, gamma in zip(slots, gammas, strict=True):
        q = learner.q[slot, : N_CHAIN - 1]
        np.testing.assert_allclose(q, chain_q_star(gamma), atol=1e-3)
        assert (q.argmax(axis=1) == RIGHT).all()


def test_greedy_frozen_policy_from_trained_prior_walks_right() -> None:
    cfg = QLearningConfig(alpha_range=(0.5, 0.5), gamma_range=(0.9, 0.9), epsilon_start=1.0,
                          epsilon_end=0.5)
    trainer = FleetQLearner(cfg, N_CHAIN)
    slots = train_chain(trainer, n_agents=4, steps=3000, seed=2)
    trainer.remove(slots[:2])  # their experience must still reach the export
    prior, visits = trainer.merged_table()
    assert visits.sum() == 4 * 3000
    evaluator = FleetQLearner(QLearningConfig(frozen=True), N_CHAIN, prior=prior)
    rng = np.random.default_rng(0)
    agents = evaluator.add(3, rng)
    states = np.zeros(3, dtype=np.int64)
    for _ in range(N_CHAIN - 1):
        actions = evaluator.act(agents, states, rng)
        assert (actions == RIGHT).all()
        states, _, _ = chain_step(states, actions)
    assert (states == N_CHAIN - 1).all()
    before = evaluator.q.copy()
    evaluator.update(agents, states * 0, actions, np.ones(3), states, False)
    np.testing.assert_array_equal(evaluator.q, before)  # frozen: no learning
    assert (evaluator.updates[agents] == 0).all()


def test_single_update_matches_hand_computation() -> None:
    cfg = QLearningConfig(alpha_range=(0.5, 0.5), gamma_range=(0.9, 0.9), alpha_decay_updates=math.inf)
    learner = FleetQLearner(cfg, 4)
    slots = learner.add(2, np.random.default_rng(0))
    learner.q[slots[0], 2] = [1.0, 3.0, 2.0]
    learner.q[slots[0], 1, 0] = 1.0
    learner.update(slots, [1, 1], [0, 2], [0.5, -1.0], [2, 3], [False, True])
    # 1 + 0.5 * (0.5 + 0.9 * 3 - 1) = 2.1; terminal: 0 + 0.5 * (-1 - 0) = -0.5
    assert learner.q[slots[0], 1, 0] == pytest.approx(2.1)
    assert learner.q[slots[1], 1, 2] == pytest.approx(-0.5)
    assert learner.visits[slots[0], 1, 0] == 1 and learner.visits[slots[1], 1, 2] == 1
    assert learner.visits.sum() == 2


def test_federated_alpha_and_gamma_override_the_agents_own() -> None:
    cfg = QLearningConfig(alpha_range=(0.5, 0.5), gamma_range=(0.9, 0.9))
    learner = FleetQLearner(cfg, 3)
    slot = learner.add(1, np.random.default_rng(0))
    learner.q[slot[0], 2] = [0.0, 0.0, 4.0]
    learner.update(slot, [0], [1], [1.0], [2], [False], alpha=np.array([0.25]), gamma=np.array([0.5]))
    assert learner.q[slot[0], 0, 1] == pytest.approx(0.25 * (1.0 + 0.5 * 4.0))


def test_learning_rate_and_epsilon_decay_with_update_count() -> None:
    cfg = QLearningConfig(alpha_range=(0.4, 0.4), alpha_decay_updates=10.0, epsilon_start=0.5,
                          epsilon_end=0.1, epsilon_decay=0.5)
    learner = FleetQLearner(cfg, 2)
    slots = learner.add(2, np.random.default_rng(0))
    np.testing.assert_allclose(learner.learning_rates(slots), [0.4, 0.4])
    for _ in range(10):
        learner.update(slots[:1], [0], [0], [0.0], [1], [False])
    np.testing.assert_allclose(learner.learning_rates(slots), [0.2, 0.4])  # alpha0 / (1 + 10 / 10)
    np.testing.assert_allclose(learner.epsilons(slots), [0.1, 0.5])  # 0.5 * 0.5**10 < end


def test_initial_parameters_drawn_per_agent_within_ranges() -> None:
    learner = FleetQLearner(QLearningConfig(), 4)
    slots = learner.add(200, np.random.default_rng(3))
    alpha, gamma = learner.learning_rates(slots), learner.discount_factors(slots)
    assert alpha.min() >= 0.1 and alpha.max() <= 0.5 and alpha.std() > 0.05
    assert gamma.min() >= 0.8 and gamma.max() <= 0.99 and gamma.std() > 0.02


def test_slots_are_reused_and_capacity_doubles() -> None:
    learner = FleetQLearner(QLearningConfig(), 3, capacity=2)
    rng = np.random.default_rng(0)
    first = learner.add(2, rng)
    np.testing.assert_array_equal(first, [0, 1])
    visit(learner, first[0], np.ones((3, 3)))
    learner.q[first] = 7.0
    more = learner.add(3, rng)
    assert learner.capacity == 8
    np.testing.assert_array_equal(more, [2, 3, 4])
    assert (learner.q[first] == 7.0).all()  # growth keeps existing agents
    learner.remove(np.array([1]))
    again = learner.add(1, rng)
    np.testing.assert_array_equal(again, [1])  # lowest free slot, reset to a fresh agent
    assert (learner.q[1] == 0.0).all() and (learner.visits[1] == 0).all()
    np.testing.assert_array_equal(learner.active_slots(), [0, 1, 2, 3, 4])


def test_fresh_agents_start_from_the_prior() -> None:
    prior = np.arange(6, dtype=float).reshape(3, 2)
    learner = FleetQLearner(QLearningConfig(n_actions=2), 3, prior=prior)
    slots = learner.add(2, np.random.default_rng(0))
    np.testing.assert_array_equal(learner.q[slots], [prior, prior])
    with pytest.raises(ConfigError) as err:
        FleetQLearner(QLearningConfig(n_actions=2), 4, prior=prior)
    assert err.value.field == "prior"


def test_an_optimistic_start_fills_fresh_tables_and_unvisited_merged_entries() -> None:
    learner = FleetQLearner(QLearningConfig(n_actions=2, initial_q=10.0), 3)
    slots = learner.add(2, np.random.default_rng(0))
    assert (learner.q[slots] == 10.0).all()
    visit(learner, slots[0], [[2, 0], [0, 0], [0, 0]])
    learner.q[slots[0], 0, 0] = 3.0
    merged, _ = learner.merged_table()
    assert merged[0, 0] == 3.0 and (np.delete(merged.ravel(), 0) == 10.0).all()
    with pytest.raises(ConfigError, match="initial_q"):
        QLearningConfig(initial_q=float("nan"))


def test_inactive_or_duplicate_slots_rejected() -> None:
    learner = FleetQLearner(QLearningConfig(), 3)
    slots = learner.add(2, np.random.default_rng(0))
    with pytest.raises(ValueError, match="active"):
        learner.act(np.array([5]), [0], np.random.default_rng(0))
    with pytest.raises(ValueError, match="distinct"):
        learner.update(np.array([slots[0], slots[0]]), [0, 0], [0, 0], [0, 0], [1, 1], False)
    with pytest.raises(ValueError, match="states"):
        learner.act(slots, [0, 3], np.random.default_rng(0))
    with pytest.raises(ValueError, match="distinct"):
        learner.remove(np.array([slots[1], slots[1]]))
    learner.remove(slots[1:])
    with pytest.raises(ValueError, match="active"):
        learner.remove(slots[1:])


def test_merged_table_is_visit_weighted_and_includes_removed_agents() -> None:
    learner = FleetQLearner(QLearningConfig(n_actions=2), 2)
    slots = learner.add(3, np.random.default_rng(0))
    visit(learner, slots[0], [[3, 0], [0, 0]])
    visit(learner, slots[1], [[1, 0], [0, 0]])
    learner.q[slots, 0, 0] = [1.0, 4.0, 10.0]
    learner.q[slots, 1, 1] = [5.0, 5.0, 5.0]  # never visited: not part of the average
    learner.remove(slots[1:2])
    merged, visits = learner.merged_table()
    assert merged[0, 0] == pytest.approx((3 * 1.0 + 1 * 4.0) / 4)
    assert visits[0, 0] == 4
    assert merged[1, 1] == 0.0 and visits[1, 1] == 0
    merged_active, _ = learner.merged_table(include_removed=False)
    assert merged_active[0, 0] == pytest.approx(1.0)


def test_take_folds_received_entries_in_by_visits_and_pool_shares_the_slots_mean() -> None:
    learner = FleetQLearner(QLearningConfig(n_actions=2), 2)
    slots = learner.add(2, np.random.default_rng(0))
    visit(learner, slots[0], [[1, 0], [0, 0]])
    visit(learner, slots[1], [[3, 0], [0, 0]])
    learner.q[slots, 0, 0] = [1.0, 5.0]
    learner.q[slots, 1, 1] = [7.0, -7.0]  # visited by nobody
    # message 0 brings entry 0 (4.0, 3 visits) to slot 0: (1 * 1.0 + 3 * 4.0) / 4
    learner.take(slots[:1], QTables(np.array([0]), np.array([0]), np.array([4.0]), np.array([3])))
    assert learner.q[slots[0], 0, 0] == pytest.approx(3.25) and learner.q[slots[1], 0, 0] == 5.0
    assert learner.visits[slots[0], 0, 0] == 1  # the received visits are not the receiver's experience
    learner.pool(slots)
    np.testing.assert_allclose(learner.q[slots, 0, 0], (1 * 3.25 + 3 * 5.0) / 4)
    np.testing.assert_array_equal(learner.q[slots, 1, 1], [7.0, -7.0])  # unvisited entries keep their own


def test_save_and_load_round_trip(tmp_path: Path) -> None:
    learner = FleetQLearner(QLearningConfig(n_actions=2), 2)
    slots = learner.add(1, np.random.default_rng(0))
    visit(learner, slots[0], [[1, 2], [3, 0]])
    learner.q[slots[0]] = [[0.5, -1.0], [2.0, 3.0]]
    path = tmp_path / "prior.npz"
    learner.save(path)
    q, visits = load_q_table(path)
    np.testing.assert_array_equal(q, [[0.5, -1.0], [2.0, 0.0]])
    np.testing.assert_array_equal(visits, [[1, 2], [3, 0]])
    fresh = FleetQLearner(QLearningConfig(n_actions=2, prior_path=str(path)), 2)
    np.testing.assert_array_equal(fresh.prior, q)
    with pytest.raises(ConfigError) as err:
        FleetQLearner(QLearningConfig(n_actions=2, prior_path=str(path)), 3)
    assert err.value.field == "prior_path"
    with pytest.raises(ConfigError) as err:
        FleetQLearner(QLearningConfig(prior_path=str(tmp_path / "missing.npz")), 2)
    assert err.value.field == "prior_path"
    save_q_table(tmp_path / "t.npz", np.ones((2, 3)), np.ones((2, 3)))
    assert load_q_table(tmp_path / "t.npz")[0].shape == (2, 3)


def test_sparse_entries_cover_visited_entries_and_cap_by_visits() -> None:
    learner = FleetQLearner(QLearningConfig(n_actions=2), 3)
    slots = learner.add(2, np.random.default_rng(0))
    visit(learner, slots[0], [[0, 5], [2, 0], [9, 2]])
    visit(learner, slots[1], [[0, 0], [0, 4], [0, 0]])
    learner.q[slots[0]] = [[0, 1], [2, 3], [4, 5]]
    learner.q[slots[1], 1, 1] = -1.5
    e = learner.sparse_entries(slots[::-1])
    np.testing.assert_array_equal(e.slot, [slots[1], slots[0], slots[0], slots[0], slots[0]])
    np.testing.assert_array_equal(e.row, [0, 1, 1, 1, 1])
    np.testing.assert_array_equal(e.index, [3, 1, 2, 4, 5])
    np.testing.assert_array_equal(e.value, [-1.5, 1, 2, 4, 5])
    np.testing.assert_array_equal(e.visits, [4, 5, 2, 9, 2])
    capped = learner.sparse_entries(slots, max_entries=2)
    np.testing.assert_array_equal(capped.slot, [slots[0], slots[0], slots[1]])
    np.testing.assert_array_equal(capped.index, [1, 4, 3])  # the 9 and 5 visits, flat order kept
    np.testing.assert_array_equal(capped.visits, [5, 9, 4])
    np.testing.assert_array_equal(capped.row, [0, 0, 1])
    with pytest.raises(ValueError):
        learner.visits[slots[0], 0, 0] = 1  # only update() counts visits


def test_sparse_entries_equal_a_scan_of_the_visit_counts_through_adds_and_removes() -> None:
    learner = FleetQLearner(QLearningConfig(), 7, capacity=2)
    rng = np.random.default_rng(5)
    slots = learner.add(3, rng)
    for step in range(300):
        if step % 50 == 49:  # vehicles leave, others arrive and reuse their slots
            learner.remove(slots[:1])
            slots = np.concatenate([slots[1:], learner.add(2, rng)])
        learner.update(slots, rng.integers(0, 7, slots.size), rng.integers(0, 3, slots.size),
                       0.0, rng.integers(0, 7, slots.size), False)
        if step % 37 == 0:
            e = learner.sparse_entries(slots)
            flat = learner.visits.reshape(learner.capacity, -1)
            rows, index = np.nonzero(flat[slots])
            np.testing.assert_array_equal(e.slot, slots[rows])
            np.testing.assert_array_equal(e.row, rows)
            np.testing.assert_array_equal(e.index, index)
            np.testing.assert_array_equal(e.visits, flat[slots[rows], index])


def test_ties_broken_randomly_and_exploration_rate() -> None:
    cfg = QLearningConfig(epsilon_start=0.0, epsilon_end=0.0)
    learner = FleetQLearner(cfg, 1)
    slots = learner.add(3000, np.random.default_rng(0))
    actions = learner.act(slots, np.zeros(3000, dtype=np.int64), np.random.default_rng(1))
    counts = np.bincount(actions, minlength=3)
    assert (counts > 900).all()  # all-zero Q-table: each action ~1/3
    learner.q[slots, 0] = [0.0, 1.0, 1.0]
    actions = learner.act(slots, np.zeros(3000, dtype=np.int64), np.random.default_rng(1))
    assert set(np.unique(actions)) == {1, 2}
    explorer = FleetQLearner(QLearningConfig(epsilon_start=0.3, epsilon_end=0.3), 1)
    agents = explorer.add(6000, np.random.default_rng(0))
    explorer.q[agents, 0] = [0.0, 0.0, 1.0]
    actions = explorer.act(agents, np.zeros(6000, dtype=np.int64), np.random.default_rng(2))
    assert np.mean(actions != 2) == pytest.approx(0.3 * 2 / 3, abs=0.03)


def test_same_seed_same_actions_and_updates() -> None:
    def run(seed: int) -> tuple[np.ndarray, np.ndarray]:
        learner = FleetQLearner(QLearningConfig(), N_CHAIN)
        slots = train_chain(learner, n_agents=5, steps=300, seed=seed)
        rng = np.random.default_rng(seed + 100)
        return learner.q[slots].copy(), learner.act(slots, np.zeros(5, dtype=np.int64), rng)

    q1, a1 = run(7)
    q2, a2 = run(7)
    q3, _ = run(8)
    np.testing.assert_array_equal(q1, q2)
    np.testing.assert_array_equal(a1, a2)
    assert not np.array_equal(q1, q3)


@pytest.mark.parametrize(
    ("field", "kwargs"),
    [
        ("n_actions", {"n_actions": 1}),
        ("alpha_range", {"alpha_range": (0.0, 0.5)}),
        ("alpha_range", {"alpha_range": (0.6, 0.5)}),
        ("gamma_range", {"gamma_range": (0.8, 1.2)}),
        ("gamma_range", {"gamma_range": 0.9}),
        ("alpha_decay_updates", {"alpha_decay_updates": 0}),
        ("epsilon_start", {"epsilon_start": 1.5}),
        ("epsilon_end", {"epsilon_start": 0.2, "epsilon_end": 0.3}),
        ("epsilon_decay", {"epsilon_decay": 0.0}),
        ("frozen", {"frozen": "yes"}),
        ("prior_path", {"prior_path": ""}),
    ],
)
def test_bad_config_raises_config_error_naming_the_field(field: str, kwargs: dict) -> None:
    with pytest.raises(ConfigError) as err:
        QLearningConfig(**kwargs)
    assert err.value.field == field
