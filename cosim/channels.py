"""The reference channels: no communication at all, and the oracle (instant, lossless, to everyone).

They separate the value of information from the cost of imperfect radios; the modelled
radios are in `cosim.radio_channel`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from cosim.awareness import Frames
from cosim.kinematics import Kinematics
from cosim.knowledge import Path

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

    def exchange(self, now_ns: int, slots: np.ndarray, messages: Frames) -> None:
        pass

    def drain(self) -> None:
        """Nothing waits to be handed over."""

    def send_offsets_ns(self, slots: np.ndarray) -> np.ndarray:
        """Messages leave at the update instant itself."""
        return np.zeros(slots.size, dtype=np.int64)

    def metrics(self) -> dict[str, object]:
        return {}


class OracleChannel(NoChannel):
    """Every learner gets every other learner's message at the instant it is sent."""

    ideal = True

    def bind(self, app: FleetApplication) -> None:
        self.app = app

    def exchange(self, now_ns: int, slots: np.ndarray, messages: Frames) -> None:
        """Q-tables need not travel: with everyone's table at hand QAvg pools them (see the application)."""
        nodes = messages.rows["sender_id"]
        self.app.receive(nodes, Frames.own(messages.rows), np.full(nodes.size, now_ns, dtype=np.int64),
                         np.full(nodes.size, Path.ORACLE, dtype=np.int8))
