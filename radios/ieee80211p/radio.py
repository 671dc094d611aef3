"""A node's 802.11p interface on a medium: send, and an optional callback for what it decodes."""

from __future__ import annotations

from collections.abc import Callable, Hashable
from typing import TYPE_CHECKING

from radios.ieee80211p.frames import AccessCategory, Frame

if TYPE_CHECKING:
    from radios.ieee80211p.medium import Medium

ReceiveCallback = Callable[[Frame, float, int], None]


class Radio:
    """A node's 802.11p interface: `send(payload, ac)`; set `on_receive` to hear decoded frames."""

    __slots__ = ("_medium", "_on_receive", "_station", "node_id", "removed")

    def __init__(self, medium: Medium, node_id: int, station: int) -> None:
        self._medium = medium
        self._station = station
        self._on_receive: ReceiveCallback | None = None
        self.node_id = node_id
        self.removed = False

    @property
    def on_receive(self) -> ReceiveCallback | None:
        """fn(frame, rx_power_dbm, time_ns), called for each frame this node decodes."""
        return self._on_receive

    @on_receive.setter
    def on_receive(self, fn: ReceiveCallback | None) -> None:
        self._on_receive = fn
        self._medium._listen(self._station, fn is not None)

    def send(self, payload: bytes, ac: AccessCategory = AccessCategory.BE,
             replace_key: Hashable | None = None) -> Frame:
        """Queue a broadcast of these payload bytes; a queued frame with the same replace_key is replaced."""
        return self._medium._send(self, payload, ac if type(ac) is AccessCategory else AccessCategory(ac),
                                  replace_key)
