"""What travels and why it got lost: frames, access categories and outcome reasons."""

from __future__ import annotations

from collections.abc import Hashable
from dataclasses import dataclass
from enum import IntEnum


class AccessCategory(IntEnum):
    """EDCA access categories, numbered by priority (not by the ACI encoding of 9.4.2.29)."""

    BK = 0
    BE = 1
    VI = 2
    VO = 3


class Reason(IntEnum):
    """Outcome of a frame at one in-range receiver, or why a queued frame never went on air.

    Reception outcomes are decided in this precedence: a signal below the sensitivity is never
    detected; otherwise a transmitting receiver hears nothing (half duplex); otherwise a receiver
    locked on an earlier frame treats it as interference; otherwise the receiver locks on it and the
    NIST draw at its minimum SINR decides between DECODED and SINR.
    """

    BELOW_SENSITIVITY = 1
    RECEIVER_BUSY = 2  # locked on another frame
    TRANSMITTING = 3  # half duplex
    NODE_REMOVED = 4  # the receiver (or the queued frame's sender) left the simulation
    QUEUE_FULL = 5  # dropped at enqueue: the access category's queue was full
    REPLACED = 6  # a newer frame with the same replace key took its place in the queue
    SINR = 7  # locked on, but lost at its minimum SINR (collision or noise)
    DECODED = 8


@dataclass(slots=True, eq=False)
class Frame:
    """A broadcast MSDU: the payload bytes travel with it so receivers get them back."""

    frame_id: int
    sender: int  # node id
    payload: bytes
    ac: AccessCategory
    enqueue_ns: int
    replace_key: Hashable | None = None
    tx_start_ns: int = -1  # set when it goes on air

    @property
    def payload_bytes(self) -> int:
        return len(self.payload)
