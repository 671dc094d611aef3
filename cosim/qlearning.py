"""Tabular Q-learning for a whole fleet at once: one row of arrays per vehicle "slot" (a `cosim.learner.Learner`).

A vehicle takes a free slot on departure (`add`) and gives it back on arrival or collision
(`remove`); capacity doubles when full. Acting and learning for all vehicles of a t_u step are a
few fancy-indexed numpy operations. Agents are heterogeneous: each draws its own initial learning
rate and discount factor; its learning rate decays with its own update count, alpha_k =
alpha0 / (1 + k / alpha_decay_updates), and so does its exploration, epsilon_k =
max(epsilon_end, epsilon_start * epsilon_decay**k).

A removed agent's experience is folded into a fleet archive, so `merged_table` can export what the
whole run learnt (visit-weighted) as the prior of a later run ("train 30 min, then freeze").

The arrays (`q`, `visits`, ...) are reallocated when the fleet grows: index them afresh after `add`.
`q` is writeable (QAvg writes into it through `take` and `pool`; a frozen learner's table should not be
federated); `visits` is a read-only view, because the learner keeps a sorted index of every visited
(slot, entry) so that `sparse_entries` costs O(visited entries), not a scan of all tables.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cosim.awareness import QTables, most_visited
from cosim.fedavg import Received, average_q_tables
from cosim.learning_config import QLearningConfig
from cosim.qtable_file import load_prior, save_q_table
from radios.config import ConfigError, check_int


@dataclass(frozen=True, eq=False)
class QEntries:
    """Flat sparse Q-table entries of several agents: entry j belongs to `slot[j]`.

    `row[j]` is the position of that slot in the slots asked for (the message row it goes into).
    """

    row: np.ndarray  # int64
    slot: np.ndarray  # int64
    index: np.ndarray  # int64, flat state * n_actions + action
    value: np.ndarray  # float64
    visits: np.ndarray  # int64


class FleetQLearner:
    """Q-tables, visit counts, learning rates and discount factors of all vehicles, by slot."""

    def __init__(self, config: QLearningConfig, n_states: int, *, prior: np.ndarray | None = None,
                 capacity: int = 16) -> None:
        check_int("n_states", n_states, low=1)
        check_int("capacity", capacity, low=1)
        self.config = config
        self.n_states = n_states
        self.n_actions = config.n_actions
        if prior is None and config.prior_path is not None:
            prior = load_prior(config.prior_path, n_states, config.n_actions)
        if prior is not None:
            prior = np.asarray(prior, dtype=np.float64)
            if prior.shape != (n_states, self.n_actions) or not np.isfinite(prior).all():
                raise ConfigError("prior", prior.shape, f"a finite ({n_states}, {self.n_actions}) Q-table")
            prior = prior.copy()
            prior.flags.writeable = False
        self.prior = prior
        self.q = np.zeros((capacity, n_states, self.n_actions))
        self._visits = np.zeros((capacity, n_states, self.n_actions), dtype=np.int32)
        self._visited = np.zeros(0, dtype=np.int64)  # sorted keys slot * n_entries + entry with visits
        self.alpha0 = np.zeros(capacity)
        self.gamma = np.zeros(capacity)
        self.updates = np.zeros(capacity, dtype=np.int64)
        self.active = np.zeros(capacity, dtype=bool)
        self._archived_weighted_q = np.zeros((n_states, self.n_actions))
        self._archived_visits = np.zeros((n_states, self.n_actions), dtype=np.int64)

    @property
    def visits(self) -> np.ndarray:
        """Visit counts (slots, n_states, n_actions), read-only: only `update` counts visits."""
        view = self._visits.view()
        view.flags.writeable = False
        return view

    @property
    def frozen(self) -> bool:
        """Greedy actions and no learning (`QLearningConfig.frozen`)."""
        return self.config.frozen

    @property
    def n_entries(self) -> int:
        """Entries of one Q-table: n_states * n_actions."""
        return self.n_states * self.n_actions

    @property
    def capacity(self) -> int:
        """Number of slots currently allocated."""
        return self.active.size

    def active_slots(self) -> np.ndarray:
        """Slots held by a vehicle, ascending."""
        return np.flatnonzero(self.active)

    # --- fleet membership -------------------------------------------------------------------------

    def add(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """Give `n` fresh agents the lowest free slots; each draws its own alpha0 and gamma."""
        check_int("n", n)
        free = np.flatnonzero(~self.active)
        if free.size < n:
            self._grow(self.active.sum() + n)
            free = np.flatnonzero(~self.active)
        slots = free[:n]
        cfg = self.config
        self.alpha0[slots] = rng.uniform(cfg.alpha_range[0], cfg.alpha_range[1], n)
        self.gamma[slots] = rng.uniform(cfg.gamma_range[0], cfg.gamma_range[1], n)
        self.q[slots] = cfg.initial_q if self.prior is None else self.prior
        self._visits[slots] = 0
        self.updates[slots] = 0
        self.active[slots] = True
        return slots

    def remove(self, slots: np.ndarray) -> None:
        """Free the slots; their experience goes to the fleet archive used by `merged_table`."""
        slots = self._slots(slots)
        if np.unique(slots).size != slots.size:
            raise ValueError("remove: slots must be distinct")
        v = self._visits[slots]
        self._archived_weighted_q += np.einsum("nsa,nsa->sa", v, self.q[slots])
        self._archived_visits += v.sum(axis=0, dtype=np.int64)
        self.active[slots] = False
        self._visited = self._visited[~np.isin(self._visited // self.n_entries, slots)]

    def _grow(self, needed: int) -> None:
        new = self.capacity
        while new < needed:
            new *= 2
        extra = new - self.capacity
        self.q = np.concatenate([self.q, np.zeros((extra, *self.q.shape[1:]))])
        self._visits = np.concatenate([self._visits, np.zeros((extra, *self._visits.shape[1:]), np.int32)])
        self.alpha0 = np.concatenate([self.alpha0, np.zeros(extra)])
        self.gamma = np.concatenate([self.gamma, np.zeros(extra)])
        self.updates = np.concatenate([self.updates, np.zeros(extra, np.int64)])
        self.active = np.concatenate([self.active, np.zeros(extra, bool)])

    # --- per-agent parameters ---------------------------------------------------------------------

    def learning_rates(self, slots: np.ndarray) -> np.ndarray:
        """Current (decayed) learning rate of each agent: alpha0 / (1 + k / alpha_decay_updates)."""
        slots = self._slots(slots)
        return self.alpha0[slots] / (1.0 + self.updates[slots] / self.config.alpha_decay_updates)

    def discount_factors(self, slots: np.ndarray) -> np.ndarray:
        """Each agent's own discount factor."""
        return self.gamma[self._slots(slots)]

    def epsilons(self, slots: np.ndarray) -> np.ndarray:
        """Current exploration probability of each agent (0 when frozen)."""
        slots = self._slots(slots)
        cfg = self.config
        if cfg.frozen:
            return np.zeros(slots.size)
        return np.maximum(cfg.epsilon_end, cfg.epsilon_start * cfg.epsilon_decay ** self.updates[slots])

    # --- acting and learning ----------------------------------------------------------------------

    def act(self, slots: np.ndarray, states: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Epsilon-greedy action per agent; ties between best actions broken uniformly from `rng`."""
        slots = self._slots(slots)
        states = self._states("states", states, slots.size)
        qs = self.q[slots, states]
        best = qs == qs.max(axis=1, keepdims=True)
        greedy = np.argmax(np.where(best, rng.random(qs.shape), -1.0), axis=1)
        if self.config.frozen:
            return greedy
        explore = rng.random(slots.size) < self.epsilons(slots)
        return np.where(explore, rng.integers(0, self.n_actions, slots.size), greedy)

    def update(self, slots: np.ndarray, states: np.ndarray, actions: np.ndarray, rewards: np.ndarray,
               next_states: np.ndarray, terminal: np.ndarray | bool, alpha: np.ndarray | None = None,
               gamma: np.ndarray | None = None) -> int:
        """One Q-learning step per agent: Q(s,a) += alpha (r + gamma max_a' Q(s',a') - Q(s,a)).

        `alpha`/`gamma` (one per slot) override the agents' own, e.g. with Algorithm 2's averages.
        Terminal transitions (collision, arrival) bootstrap nothing; their `next_states` are ignored.
        Slots must be distinct. A frozen learner does nothing. Returns the number of agents that learnt.
        """
        if self.config.frozen:
            return 0
        slots = self._slots(slots)
        if np.unique(slots).size != slots.size:
            raise ValueError("update: slots must be distinct (one transition per agent)")
        n = slots.size
        states = self._states("states", states, n)
        actions = np.asarray(actions, dtype=np.int64).reshape(n)
        if ((actions < 0) | (actions >= self.n_actions)).any():
            raise ValueError(f"actions must be in [0, {self.n_actions})")
        terminal = _one_per_agent(np.asarray(terminal, dtype=bool), n)
        next_states = np.where(terminal, 0, _one_per_agent(np.asarray(next_states, dtype=np.int64), n))
        next_states = self._states("next_states", next_states, n)
        rewards = self._per_agent("rewards", rewards, n)
        a = self.learning_rates(slots) if alpha is None else self._per_agent("alpha", alpha, n)
        g = self.gamma[slots] if gamma is None else self._per_agent("gamma", gamma, n)
        bootstrap = np.where(terminal, 0.0, self.q[slots, next_states].max(axis=1))
        current = self.q[slots, states, actions]
        self.q[slots, states, actions] = current + a * (rewards + g * bootstrap - current)
        self._visits[slots, states, actions] += 1
        first = self._visits[slots, states, actions] == 1
        if first.any():
            new = np.sort(slots[first] * self.n_entries + states[first] * self.n_actions + actions[first])
            self._visited = np.insert(self._visited, np.searchsorted(self._visited, new), new)
        self.updates[slots] += 1
        return n

    # --- export -----------------------------------------------------------------------------------

    def merged_table(self, slots: np.ndarray | None = None, *,
                     include_removed: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Visit-weighted average Q-table (and summed visits) of the slots (default: all active).

        With `include_removed`, removed agents' experience counts too. Entries nobody visited take the
        prior's value (`initial_q` without a prior).
        """
        slots = self.active_slots() if slots is None else self._slots(slots)
        v = self._visits[slots]
        weighted = np.einsum("nsa,nsa->sa", v, self.q[slots])
        total = v.sum(axis=0, dtype=np.int64)
        if include_removed:
            weighted = weighted + self._archived_weighted_q
            total = total + self._archived_visits
        fallback = np.full_like(weighted, self.config.initial_q) if self.prior is None else self.prior
        merged = np.where(total > 0, weighted / np.maximum(total, 1), fallback)
        return merged, total

    def sparse_entries(self, slots: np.ndarray, max_entries: int | None = None) -> QEntries:
        """Visited entries of each slot's Q-table, for awareness messages (`qtable` federation).

        Ordered by the given slots, then by flat index. With `max_entries`, each agent keeps only its
        most visited entries (ties: lower index first).
        """
        slots = self._slots(slots)
        e = self.n_entries
        starts = np.searchsorted(self._visited, slots * e)
        lengths = np.searchsorted(self._visited, (slots + 1) * e) - starts
        if max_entries is not None:
            check_int("max_entries", max_entries)
        rows = np.repeat(np.arange(slots.size), lengths)
        at = np.repeat(starts - np.cumsum(lengths) + lengths, lengths) + np.arange(rows.size)
        keys = self._visited[at]
        owner, index = np.divmod(keys, e)
        counts = self._visits.reshape(self.capacity, e)[owner, index].astype(np.int64)
        if max_entries is not None and (lengths > max_entries).any():
            keep = most_visited(rows, counts, max_entries)  # ties: lower index first
            rows, owner, index, counts = rows[keep], owner[keep], index[keep], counts[keep]
        values = self.q.reshape(self.capacity, e)[owner, index]
        return QEntries(rows, owner, index, values, counts)

    def shared(self, slots: np.ndarray, max_entries: int) -> QTables:
        """The most visited entries of each slot's table, for its message (`qtable` federation)."""
        e = self.sparse_entries(slots, max_entries)
        return QTables(e.row, e.index, e.value, e.visits)

    def take(self, receivers: np.ndarray, entries: QTables) -> None:
        """QAvg of received entries into the receivers' tables; entry j came with message `entries.row[j]`,
        received by slot `receivers[entries.row[j]]`."""
        zeros = np.zeros(receivers.size)
        average_q_tables(self.q, self.visits, Received(receivers, zeros, zeros, zeros, *entries))

    def pool(self, slots: np.ndarray) -> None:
        """QAvg over everyone's table at hand: each visited entry of `slots` becomes their visit-weighted mean."""
        merged, total = self.merged_table(slots, include_removed=False)
        self.q[slots] = np.where(total > 0, merged, self.q[slots])

    def save(self, path: str | Path, slots: np.ndarray | None = None) -> None:
        """Save `merged_table(slots)` (incl. removed agents) as a prior for a later run."""
        q, visits = self.merged_table(slots)
        save_q_table(path, q, visits)

    # --- validation -------------------------------------------------------------------------------

    def _slots(self, slots: np.ndarray) -> np.ndarray:
        slots = np.asarray(slots, dtype=np.int64).reshape(-1)
        if ((slots < 0) | (slots >= self.capacity)).any() or not self.active[slots].all():
            raise ValueError("slots must be active slots of this learner")
        return slots

    def _states(self, name: str, states: np.ndarray, n: int) -> np.ndarray:
        states = _one_per_agent(np.asarray(states, dtype=np.int64), n)
        if ((states < 0) | (states >= self.n_states)).any():
            raise ValueError(f"{name} must be in [0, {self.n_states})")
        return states

    @staticmethod
    def _per_agent(name: str, values: np.ndarray, n: int) -> np.ndarray:
        values = _one_per_agent(np.asarray(values, dtype=np.float64), n)
        if not np.isfinite(values).all():
            raise ValueError(f"{name} must be finite")
        return values


def _one_per_agent(values: np.ndarray, n: int) -> np.ndarray:
    """`values` as n values, one per agent (a scalar is repeated); as given when it has that shape
    already (broadcast_to costs more than the update it serves)."""
    return values if values.shape == (n,) else np.broadcast_to(values, (n,))
