"""The channel seam (what carries awareness messages between learners) and the reference channels:
no communication at all, and the oracle (instant, lossless, to everyone).

The reference channels separate the value of information from the cost of imperfect radios; the
modelled radios are in `cosim.radio_channel`. A channel never calls into the application: the
application hands it messages (`exchange`) and takes what arrived (`drain`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from cosim.awareness import Frames
from cosim.kinematics import Kinematics
from cosim.knowledge import Route
from cosim.metrics import CommMetrics


@dataclass(frozen=True, eq=False)
class Deliveries:
    """(receiver, message) pairs: `receiver[k]` (a node id) got row `row[k]` of `messages` at
    `arrival_ns[k]` by `path[k]` (a `Route`)."""

    receiver: np.ndarray
    messages: Frames
    row: np.ndarray
    arrival_ns: np.ndarray
    path: np.ndarray


def frame_pairs(fanout: np.ndarray, sizes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every (receiver, record) pair of a batch of frames: frame i reached `fanout[i]` receivers and
    carries `sizes[i]` records. Indices are into the concatenated receivers and records of the batch."""
    pairs = fanout * sizes
    frame = np.repeat(np.arange(fanout.size), pairs)
    within = np.arange(frame.size) - np.repeat(np.cumsum(pairs) - pairs, pairs)
    receiver = (np.cumsum(fanout) - fanout)[frame] + within // sizes[frame]
    record = (np.cumsum(sizes) - sizes)[frame] + within % sizes[frame]
    return receiver, record


class Channel(Protocol):
    """Carries awareness messages between learners (slots, with radio node ids)."""

    #: Every learner has everyone's message at once (QAvg may then pool all tables).
    ideal: bool

    def attach(self, slots: np.ndarray, node_ids: np.ndarray) -> None: ...

    def detach(self, slots: np.ndarray) -> None: ...

    def move(self, kin: Kinematics, rows: np.ndarray, slots: np.ndarray) -> None: ...

    def exchange(self, now_ns: int, slots: np.ndarray, messages: Frames) -> None: ...

    def send_offsets_ns(self, slots: np.ndarray) -> np.ndarray: ...

    def drain(self) -> list[Deliveries]:
        """What arrived since the last drain, in the order to store it."""
        ...

    def metrics(self, outcomes: CommMetrics) -> dict[str, object]:
        """The channel's metrics, given what the application made of its deliveries."""
        ...


class NoChannel:
    """Nothing is sent, nothing received: every vehicle knows only what it senses itself."""

    ideal = False

    def attach(self, slots: np.ndarray, node_ids: np.ndarray) -> None:
        pass

    def detach(self, slots: np.ndarray) -> None:
        pass

    def move(self, kin: Kinematics, rows: np.ndarray, slots: np.ndarray) -> None:
        pass

    def exchange(self, now_ns: int, slots: np.ndarray, messages: Frames) -> None:
        pass

    def drain(self) -> list[Deliveries]:
        """Nothing waits to be handed over."""
        return []

    def send_offsets_ns(self, slots: np.ndarray) -> np.ndarray:
        """Messages leave at the update instant itself."""
        return np.zeros(slots.size, dtype=np.int64)

    def metrics(self, outcomes: CommMetrics) -> dict[str, object]:
        return {}


class OracleChannel(NoChannel):
    """Every learner gets every other learner's message at the instant it is sent."""

    ideal = True

    def __init__(self) -> None:
        self._sent: list[Deliveries] = []

    def exchange(self, now_ns: int, slots: np.ndarray, messages: Frames) -> None:
        """Q-tables need not travel: with everyone's table at hand QAvg pools them (see `cosim.fedavg`)."""
        nodes = messages.rows["sender_id"]
        n = nodes.size
        self._sent.append(Deliveries(np.repeat(nodes, n), Frames.own(messages.rows), np.tile(np.arange(n), n),
                                     np.full(n * n, now_ns, dtype=np.int64),
                                     np.full(n * n, Route.ORACLE, dtype=np.int8)))

    def drain(self) -> list[Deliveries]:
        """Everything sent, delivered at its send instant."""
        sent, self._sent = self._sent, []
        return sent
