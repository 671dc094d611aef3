"""How a message ended: every push, pull and delivered message carries one of these codes."""

from __future__ import annotations

from enum import IntEnum


class Outcome(IntEnum):
    """The fate of a message; PENDING means still in flight when the records were read."""

    PENDING = 0
    DELIVERED = 1
    SUPERSEDED = 2  # reached the server after a newer message of the same sender: not stored
    NO_COVERAGE = 3
    HARQ_EXHAUSTED = 4
    DISCARDED = 5  # PDCP discard timer expired before the first segment was sent
    SERVER_DOWN = 6
    BASE_STATION_DOWN = 7
    UE_REMOVED = 8

    @property
    def label(self) -> str:
        """The reason as written in the records, e.g. "harq exhausted"."""
        return self.name.lower().replace("_", " ")


OUTCOME_LABELS: tuple[str, ...] = tuple(o.label for o in Outcome)
