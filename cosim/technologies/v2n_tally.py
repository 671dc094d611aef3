"""A V2N run's push and pull records summarised as the run goes, so that their tables stay short.

The relay's tables (`radios.relay.V2nRelay.pushes` and `.pulls`) get a row per push and per pull: hundreds
of bytes per vehicle and second, the largest thing a long run kept. Once the leading rows are final (no
longer pending) they are retired into running totals: outcomes by `Outcome`, the uplink latency of the
stored pushes and the round trip of the delivered pulls (`radios.durations.DurationSummary`), and what
became of each message the relay server stored (`ServerFates`). A read combines the totals with the rows
still held, on copies, so reading changes nothing in the run.
"""

from __future__ import annotations

import copy
from typing import TYPE_CHECKING

import numpy as np

from radios.durations import DurationSummary
from radios.outcomes import Outcome
from radios.units import s_to_ns

if TYPE_CHECKING:
    from radios.records import Table
    from radios.relay import V2nRelay

#: Rows a table holds before its final leading rows are retired (a few seconds of the merge fleet).
RETIRE_AFTER_ROWS = 4096
_NEVER = 1 << 62  # later than any run
FATES = ("delivered", "in store at end", "replaced unread", "expired unread", "lost in restart")


class ServerFates:
    """What became of each message the relay server stored (the pushes it stored, in the order the server
    got them): delivered to some receiver (its (sender, push_ns) among the delivered rows, even through a
    relay's copy), or, delivered to none, whichever came first of replaced (the sender's next stored
    message), expired (its TTL) and lost in a restart (an outage's start), or still in store at the end.

    A message is settled when it is first reached; the others wait, few at any time. A reach can come
    before its push is retired (by a relay's copy): it waits in `_early` while its push may still be held
    (pushed at or after the oldest push row held). A sender's stored messages are taken in server order
    within each retired block and in row order across blocks (one push per update apart, a vehicle's
    pushes reach the server in the order sent)."""

    def __init__(self, ttl_s: float, outages_s: tuple[tuple[float, float], ...]) -> None:
        self.ttl_ns = s_to_ns(ttl_s)
        self.starts_ns = np.array([*sorted(s_to_ns(start) for start, _ in outages_s), _NEVER], dtype=np.int64)
        self.stored = 0
        self.delivered = 0
        self._open: dict[tuple[int, int], list[int]] = {}  # (sender, push_ns) -> [server_ns, replaced_ns]
        self._newest: dict[int, tuple[int, int]] = {}  # sender -> its newest stored message, while open
        self._early: set[tuple[int, int]] = set()
        self._early_kept = 0  # `_early`'s size when last pruned

    def reached(self, pairs: np.ndarray, held_from_push_ns: int) -> None:
        """Messages delivered to someone, as (sender, push_ns) rows; pushes before `held_from_push_ns` are
        all retired (and, if stored, already given to `store`)."""
        for key in zip(pairs[:, 0].tolist(), pairs[:, 1].tolist(), strict=True):
            if not self._settle(key) and key[1] >= held_from_push_ns:
                self._early.add(key)
        if len(self._early) > 2 * self._early_kept + 1024:
            self._early = {key for key in self._early if key[1] >= held_from_push_ns}
            self._early_kept = len(self._early)

    def store(self, sender: np.ndarray, push_ns: np.ndarray, server_ns: np.ndarray) -> None:
        """Stored pushes, in row order."""
        order = np.lexsort((server_ns, sender))  # stable: by sender, then server time, then row
        for node, pushed, arrived in zip(sender[order].tolist(), push_ns[order].tolist(),
                                         server_ns[order].tolist(), strict=True):
            self.stored += 1
            previous = self._newest.pop(node, None)
            if previous is not None:
                self._open[previous][1] = arrived
            key = (node, pushed)
            if key in self._early:
                self._early.discard(key)
                self.delivered += 1
            else:
                self._open[key] = [arrived, _NEVER]
                self._newest[node] = key

    def _settle(self, key: tuple[int, int]) -> bool:
        if self._open.pop(key, None) is None:
            return False
        self.delivered += 1
        if self._newest.get(key[0]) == key:
            del self._newest[key[0]]
        return True

    def counts(self, now_ns: int) -> dict[str, int]:
        """Every stored message by fate at `now_ns`, `sent` the stored ones."""
        waiting = np.array([(push_ns, server_ns, replaced) for (_, push_ns), (server_ns, replaced)
                            in self._open.items()], dtype=np.int64).reshape(-1, 3)
        push_ns, server_ns, replaced = waiting.T
        restart = self.starts_ns[np.searchsorted(self.starts_ns[:-1], server_ns, side="right")]
        ends = np.vstack([replaced, push_ns + self.ttl_ns, restart])
        fate = np.where(ends.min(axis=0) > now_ns, 1, 2 + ends.argmin(axis=0))
        counts = np.bincount(fate, minlength=len(FATES))
        counts[0] = self.delivered
        return {"sent": self.stored, **dict(zip(FATES, counts.tolist(), strict=True))}


class V2nTally:
    """Running totals of the final rows retired from a V2N relay's push and pull tables."""

    def __init__(self, v2n: V2nRelay) -> None:
        self.v2n = v2n
        config = v2n.server.config
        self.fates = ServerFates(config.ttl_s, config.outages_s)
        self.push_outcomes = np.zeros(len(Outcome), np.int64)
        self.pull_outcomes = np.zeros(len(Outcome), np.int64)
        self.uplink = DurationSummary()
        self.round_trip = DurationSummary()

    def retire(self) -> None:
        """Retire the final leading rows of both tables once either holds `RETIRE_AFTER_ROWS` rows."""
        pushes, pulls = self.v2n.pushes, self.v2n.pulls
        if max(len(pushes) - pushes.first_row, len(pulls) - pulls.first_row) < RETIRE_AFTER_ROWS:
            return
        self.v2n.lte.expire()
        self._take_reached()
        self._add_pushes(pushes.retire(pushes.first_row + _final_rows(pushes.column("outcome"))))
        self._add_pulls(pulls.retire(pulls.first_row + _final_rows(pulls.column("outcome"))))

    def _take_reached(self) -> None:
        """Hand the messages delivered so far to `fates`, while every push row held is still unseen by it."""
        held = self.v2n.pushes.column("push_ns")
        held_from_ns = int(held[0]) if held.size else self.v2n.lte.env.now
        del held  # a view of the table, which must not be exported when rows are retired
        self.fates.reached(self.v2n.deliveries.take_reached(), held_from_ns)

    def _add_pushes(self, rows: dict[str, np.ndarray]) -> None:
        outcome = rows["outcome"]
        self.push_outcomes += np.bincount(outcome, minlength=len(Outcome))
        stored = outcome == Outcome.DELIVERED
        self.uplink.add(rows["server_ns"][stored] - rows["push_ns"][stored])
        self.fates.store(rows["node"][stored], rows["push_ns"][stored], rows["server_ns"][stored])

    def _add_pulls(self, rows: dict[str, np.ndarray]) -> None:
        outcome = rows["outcome"]
        self.pull_outcomes += np.bincount(outcome, minlength=len(Outcome))
        done = outcome == Outcome.DELIVERED
        self.round_trip.add(rows["delivered_ns"][done] - rows["pull_ns"][done])

    def read(self) -> V2nTally:
        """The totals over every row so far (a copy: the rows held stay in their tables)."""
        self.v2n.lte.expire()
        self._take_reached()
        whole = copy.deepcopy(self, {id(self.v2n): self.v2n})
        whole._add_pushes(_held(self.v2n.pushes))
        whole._add_pulls(_held(self.v2n.pulls))
        return whole


def _final_rows(outcome: np.ndarray) -> int:
    """How many leading rows are final (their outcome no longer pending)."""
    pending = np.flatnonzero(outcome == Outcome.PENDING)
    return int(pending[0]) if pending.size else outcome.size


def _held(table: Table) -> dict[str, np.ndarray]:
    """The rows a table holds, as raw int64 columns (copies)."""
    return {name: table.column(name).copy() for name in table.names}

