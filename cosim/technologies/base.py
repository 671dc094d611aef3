"""What the channel needs of a radio technology (`cosim.technologies` registers them)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from cosim.knowledge import Route


@dataclass(frozen=True, eq=False)
class Arrival:
    """Payloads that reached receivers: each of `receivers` (node ids) got every payload, receiver k at
    `arrival_ns[k]`. An 802.11p frame is one payload with its receivers; an LTE pull response is the
    messages served to its one puller. `relayed` (per payload; None: none) marks the payloads that came
    whole through a relay, such as a message a relay pushed to the server for its sender."""

    payloads: list[bytes]
    receivers: np.ndarray
    arrival_ns: np.ndarray
    relayed: np.ndarray | None = None


class RadioTechnology(Protocol):
    """What the channel needs of a technology."""

    #: How a message it delivers directly reached its receiver (the deliveries' `path`).
    route: Route
    #: The largest payload one send may carry, in bytes (None: none that the model enforces).
    max_payload_bytes: int | None

    def add(self, node: int) -> None:
        """Give node `node` this radio (positions follow with `set_positions`)."""

    def remove(self, node: int) -> None:
        """The node leaves: what it had queued is lost."""

    def set_positions(self, nodes: np.ndarray, xy_m: np.ndarray) -> None:
        """Positions (n, 2) of nodes that have this radio, constant until the next call."""

    def send(self, node: int, payload: bytes) -> None:
        """Send `payload` from `node` now (broadcast, or to the server and back: the technology's protocol)."""

    def take(self) -> list[Arrival]:
        """What arrived since the last take, in arrival order."""

    def waiting(self) -> list[Arrival]:
        """What arrived since the last take, left in place (at the end of a run: never handed over)."""

    @property
    def sent(self) -> dict[str, int]:
        """Sends handed to the radio, by kind (e.g. frames; pushes and pulls)."""

    def transport(self) -> dict[str, dict[str, int]]:
        """Accounting entries (`cosim.accounting`): each kind of send and the fate of every one."""

    def metrics(self) -> dict[str, object]:
        """The technology's own metrics (latencies, outcomes, channel load)."""
