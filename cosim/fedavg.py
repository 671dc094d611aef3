"""Algorithm 2 (federated averaging) for the whole fleet at once, from flat arrays of received messages.

Each received message names its `receiver` (an index into the own-value arrays and into the first
axis of the Q-tables, e.g. the learner slot); a receiver's messages form its group, and every
group mean is an `np.bincount`, never a loop over vehicles. Modes:

- ``"none"``: nothing is averaged; every vehicle keeps its own values.
- ``"scalars"``: the paper's Algorithm 2. Reward, learning rate and discount factor become the mean
  over the received messages and the own value (the own value counts once, like one message).
- ``"qtable"``: ``"scalars"`` plus QAvg (goes beyond the paper): each Q-entry becomes the
  visit-weighted mean of the own entry and the received ones; entries with no visits anywhere keep
  the own value. The receiver's visit counts stay its own experience (adding the received counts
  would count the same experience again at every exchange).

A vehicle with no received message keeps its own values exactly. Every row given counts: drop
stale rows and duplicates (the same sender over two paths) first, e.g. with `freshest_per_sender`.
`FleetFederation` runs it at each update of a fleet, from its knowledge table and received Q-tables.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from cosim.awareness import Frames, QTables
from cosim.knowledge import DISCOUNT, LEARNING_RATE, REWARD, Knowledge
from cosim.learner import Learner
from radios.config import check_choice

FEDAVG_MODES = ("none", "scalars", "qtable")


def check_mode(mode: str) -> None:
    """Raise ConfigError (field ``fedavg``) unless `mode` is one of FEDAVG_MODES."""
    check_choice("fedavg", mode, FEDAVG_MODES)


@dataclass(frozen=True, eq=False)
class Received:
    """Messages received since the last update, as flat arrays (one row per message).

    Optional sparse Q-tables are flat over entries: entry j belongs to message `q_message[j]`, has
    flat index `q_index[j]` (state * n_actions + action), value `q_value[j]` and `q_visits[j]` visits.
    """

    receiver: np.ndarray
    reward: np.ndarray
    learning_rate: np.ndarray
    discount_factor: np.ndarray
    q_message: np.ndarray | None = None
    q_index: np.ndarray | None = None
    q_value: np.ndarray | None = None
    q_visits: np.ndarray | None = None

    def __post_init__(self) -> None:
        n = np.shape(self.receiver)
        if len(n) != 1 or any(np.shape(a) != n for a in (self.reward, self.learning_rate,
                                                           self.discount_factor)):
            raise ValueError("Received: receiver, reward, learning_rate, discount_factor must be equal 1-D")
        q = (self.q_message, self.q_index, self.q_value, self.q_visits)
        if any(a is None for a in q) and not all(a is None for a in q):
            raise ValueError("Received: give all of q_message, q_index, q_value, q_visits or none")
        if self.q_message is not None:
            m = np.shape(self.q_message)
            if len(m) != 1 or any(np.shape(a) != m for a in q):
                raise ValueError("Received: the q_* arrays must be equal 1-D")

    @property
    def has_q_tables(self) -> bool:
        """Whether the messages carry sparse Q-tables."""
        return self.q_message is not None

    @classmethod
    def from_frames(cls, frames: Frames, receiver: np.ndarray, keep: np.ndarray | None = None) -> Received:
        """Rows of decoded frames, row i received by `receiver[i]`.

        `keep` (bool per row) drops rows first, e.g. stale ones (older than the freshness limit) or
        duplicates heard over a second path.
        """
        n = frames.rows.size
        receiver = np.asarray(receiver)
        keep = np.ones(n, bool) if keep is None else np.asarray(keep, dtype=bool)
        if receiver.shape != (n,) or keep.shape != (n,):
            raise ValueError("Received.from_frames: receiver and keep need one value per row")
        rows = np.flatnonzero(keep)
        got = frames.rows[rows]
        received = cls(receiver[rows], got["reward"], got["learning_rate"], got["discount_factor"])
        if frames.q is None:
            return received
        q = frames.q.of_rows(rows)
        return replace(received, q_message=q.row, q_index=q.index, q_value=q.value, q_visits=q.visits)

    @classmethod
    def empty(cls) -> Received:
        """No message received."""
        z = np.zeros(0)
        return cls(np.zeros(0, dtype=np.int64), z, z, z)


class Federated(NamedTuple):
    """What Algorithm 2 hands to the Q-update, per receiver id: unpacks as (reward, alpha, gamma)."""

    reward: np.ndarray
    learning_rate: np.ndarray
    discount_factor: np.ndarray


def freshest_per_sender(receiver: np.ndarray, sender_id: np.ndarray, timestamp_ns: np.ndarray, *,
                        now_ns: int | None = None, max_age_ns: int | None = None) -> np.ndarray:
    """Keep mask: per (receiver, sender) only the newest message, and none older than `max_age_ns`.

    So a sender counts once in Algorithm 2 however many paths (direct, via the server, relayed) or
    delayed copies brought it; among equal timestamps the first row wins.
    """
    receiver, sender, stamp = (np.asarray(a, dtype=np.int64) for a in (receiver, sender_id, timestamp_ns))
    if not receiver.shape == sender.shape == stamp.shape or receiver.ndim != 1:
        raise ValueError("freshest_per_sender: receiver, sender_id, timestamp_ns must be equal 1-D")
    fresh = np.ones(receiver.size, dtype=bool)
    if max_age_ns is not None:
        if now_ns is None:
            raise ValueError("freshest_per_sender: max_age_ns needs now_ns")
        fresh = (now_ns - stamp) <= max_age_ns
    rows = np.flatnonzero(fresh)
    order = rows[np.lexsort((-stamp[rows], sender[rows], receiver[rows]))]
    first = np.ones(order.size, dtype=bool)
    first[1:] = (receiver[order][1:] != receiver[order][:-1]) | (sender[order][1:] != sender[order][:-1])
    keep = np.zeros(receiver.size, dtype=bool)
    keep[order[first]] = True
    return keep


def group_mean_with_own(own: np.ndarray, receiver: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Per receiver, the mean of its own value and the values it received (own exactly if none)."""
    own = np.asarray(own, dtype=np.float64)
    receiver = _receivers(receiver, own.shape[0])
    n = own.shape[0]
    total = np.bincount(receiver, weights=np.asarray(values, dtype=np.float64), minlength=n)
    count = np.bincount(receiver, minlength=n)
    return np.where(count > 0, (own + total) / (1 + count), own)


def average_scalars(own_reward: np.ndarray, own_learning_rate: np.ndarray,
                    own_discount_factor: np.ndarray, received: Received) -> Federated:
    """Algorithm 2: reward, learning rate and discount factor averaged over received + own."""
    r = received.receiver
    return Federated(
        group_mean_with_own(own_reward, r, received.reward),
        group_mean_with_own(own_learning_rate, r, received.learning_rate),
        group_mean_with_own(own_discount_factor, r, received.discount_factor),
    )


def average_q_tables(q: np.ndarray, visits: np.ndarray, received: Received) -> None:
    """QAvg in place: q[i, e] <- (v_i,e q_i,e + sum_m v_m,e q_m,e) / (v_i,e + sum_m v_m,e).

    `q` and `visits` are (receivers, n_states, n_actions) or (receivers, entries), C-contiguous;
    only the (receiver, entry) pairs that were received are touched.
    """
    if not received.has_q_tables:
        raise ValueError("average_q_tables: the received messages carry no Q-tables")
    if not q.flags.c_contiguous or q.shape != visits.shape or q.ndim not in (2, 3):
        raise ValueError("average_q_tables: q and visits must be equal C-contiguous (n, S, A) arrays")
    n_rows = q.shape[0]
    n_entries = int(np.prod(q.shape[1:]))
    q_flat = q.reshape(n_rows, n_entries)
    v_flat = visits.reshape(n_rows, n_entries)
    message = np.asarray(received.q_message, dtype=np.int64)
    if ((message < 0) | (message >= received.receiver.size)).any():
        raise ValueError("q_message must index the received messages")
    row = _receivers(received.receiver, n_rows)[message]
    index = np.asarray(received.q_index, dtype=np.int64)
    if ((index < 0) | (index >= n_entries)).any():
        raise ValueError(f"q_index must be in [0, {n_entries})")
    weight = np.asarray(received.q_visits, dtype=np.float64)
    value = np.asarray(received.q_value, dtype=np.float64)
    if (weight < 0).any() or not np.isfinite(value).all():
        raise ValueError("q_visits must be >= 0 and q_value finite")
    keys, inverse = np.unique(row * n_entries + index, return_inverse=True)
    weighted_sum = np.bincount(inverse, weights=weight * value, minlength=keys.size)
    weight_sum = np.bincount(inverse, weights=weight, minlength=keys.size)
    rows, cols = np.divmod(keys, n_entries)
    own_weight = v_flat[rows, cols].astype(np.float64)
    own_value = q_flat[rows, cols]
    total = own_weight + weight_sum
    averaged = (own_weight * own_value + weighted_sum) / np.where(total > 0, total, 1.0)
    q_flat[rows, cols] = np.where(total > 0, averaged, own_value)


def federate(mode: str, own_reward: np.ndarray, own_learning_rate: np.ndarray,
             own_discount_factor: np.ndarray, received: Received, *, q: np.ndarray | None = None,
             visits: np.ndarray | None = None) -> Federated:
    """The single entry point: apply federation `mode` (validated) to every receiver at once.

    Returns the values for the Q-update; with ``"qtable"`` the Q-tables `q` are averaged in place.
    """
    check_mode(mode)
    if mode == "none":
        return Federated(*(np.array(a, dtype=np.float64) for a in
                           (own_reward, own_learning_rate, own_discount_factor)))
    result = average_scalars(own_reward, own_learning_rate, own_discount_factor, received)
    if mode == "qtable":
        if q is None or visits is None:
            raise ValueError("federate('qtable'): give the receivers' q and visits")
        if received.has_q_tables:
            average_q_tables(q, visits, received)
    return result


def _receivers(receiver: np.ndarray, n: int) -> np.ndarray:
    receiver = np.asarray(receiver)
    if receiver.size and (not np.issubdtype(receiver.dtype, np.integer)
                          or receiver.min() < 0 or receiver.max() >= n):
        raise ValueError(f"receiver ids must be integers in [0, {n})")
    return receiver.astype(np.int64)


class FleetFederation:
    """Algorithm 2 at each learner's update: the reward, learning rate and discount factor averaged over
    the fresh messages received since its last update; with ``qtable``, QAvg over the Q-tables received
    meanwhile, or, on an ideal channel (`pooled`: everyone's table at hand), over everyone's."""

    def __init__(self, mode: str, *, frozen: bool, pooled: bool, freshness_ns: int) -> None:
        check_mode(mode)
        self.mode = mode
        self.averages_q = mode == "qtable" and not frozen
        self.pooled = pooled
        self.freshness_ns = freshness_ns
        self._inbox: list[tuple[np.ndarray, np.ndarray, QTables]] = []  # (receiver slots, row, entries)

    def received(self, receivers: np.ndarray, row: np.ndarray, q: QTables | None) -> None:
        """Keep the Q-tables of these deliveries (`receivers[k]` got row `row[k]`) for the next update."""
        if q is not None and self.averages_q and not self.pooled:
            self._inbox.append((receivers, row, q))

    def federate(self, now_ns: int, slots: np.ndarray, own_reward: np.ndarray, learner: Learner,
                 knowledge: Knowledge, last_update_ns: np.ndarray) -> Federated:
        """The values each learner of `slots` updates with (its Q-table averaged in place for ``qtable``)."""
        own_alpha = learner.learning_rates(slots)
        own_gamma = learner.discount_factors(slots)
        if self.mode == "none":
            return Federated(own_reward, own_alpha, own_gamma)
        k = knowledge
        mask = k.fresh(slots, now_ns, self.freshness_ns) & k.received_since(slots, last_update_ns)
        mask[np.arange(slots.size), slots] = False
        local, sender = np.nonzero(mask)
        received = Received(local, k.values[REWARD][slots[local], sender],
                            k.values[LEARNING_RATE][slots[local], sender], k.values[DISCOUNT][slots[local], sender])
        fed = federate("scalars", own_reward, own_alpha, own_gamma, received)
        if self.averages_q:
            self._average_q_tables(slots, learner)
        return fed

    def _average_q_tables(self, slots: np.ndarray, learner: Learner) -> None:
        """QAvg of the Q-tables received since the last update (pooled: everyone's)."""
        inbox, self._inbox = self._inbox, []
        if self.pooled:
            learner.pool(slots)
            return
        parts: list[tuple[np.ndarray, ...]] = []
        base = 0
        for receivers, record, q in inbox:
            live = np.isin(receivers, slots)
            receivers, record = receivers[live], record[live]
            if receivers.size == 0:
                continue
            counts = np.bincount(q.row, minlength=int(record.max()) + 1)
            starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
            lengths = counts[record]
            message = base + np.repeat(np.arange(record.size), lengths)
            entry = np.repeat(starts[record] - np.cumsum(lengths) + lengths, lengths) + np.arange(lengths.sum())
            parts.append((receivers, message, q.index[entry], q.value[entry], q.visits[entry]))
            base += record.size
        if not parts:
            return
        receiver, message, q_index, q_value, q_visits = (np.concatenate(c) for c in zip(*parts, strict=True))
        learner.take(receiver, QTables(message, q_index, q_value, q_visits))
