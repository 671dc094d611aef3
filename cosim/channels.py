"""The reference channels: no communication at all, and the oracle (instant, lossless, to everyone).

They separate the value of information from the cost of imperfect radios; the modelled
radios are in `cosim.radio_channel`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from cosim.kinematics import Kinematics
from cosim.knowledge import Path
from cosim.message_batch import MessageBatch

if TYPE_CHECKING:
    from cosim.application import FleetApplication


class NoChannel:
    """Nothing is sent, nothing received: every vehicle knows only what it senses itself."""

    ideal = False

    def bind(self, app: FleetApplication) -> None:
        pass

    def attach(self, slots: np.ndarray, node_ids: np.ndarray) -> None:
        pass

    def detach(self, slots: np.ndarray) -> None:
        pass

    def move(self, kin: Kinematics, rows: np.ndarray, slots: np.ndarray) -> None:
        pass

    def exchange(self, now_ns: int, slots: np.ndarray, batch: MessageBatch) -> None:
        pass

    def metrics(self) -> dict[str, object]:
        return {}


class OracleChannel(NoChannel):
    """Every learner gets every other learner's message at the instant it is sent."""

    ideal = True

    def bind(self, app: FleetApplication) -> None:
        self.app = app

    def exchange(self, now_ns: int, slots: np.ndarray, batch: MessageBatch) -> None:
        nodes = batch.sender_id
        self.app.receive(nodes, batch, np.full(nodes.size, now_ns, dtype=np.int64),
                         np.full(batch.n_rows, Path.ORACLE, dtype=np.int8))
