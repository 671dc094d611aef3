"""Every awareness message's outcome, per level and path, from the records and counters at the end of a run.

DESIGN: every message is delivered (with its times) or dropped with a reason. Each entry here is
`{"sent": n, <outcome>: count, ...}` with `sent` equal to the sum of the outcomes; what was still on its
way when the run ended is "pending at end". The levels, in the order a message meets them:

- application sends: messages the learners handed to the channel -> to radios, sender left (before its
  send time), pending at end (its send time after the end);
- transport: 802.11p frames handed to the MAC -> on air, dropped by `Reason` (IEEE 802.11 EDCA queues),
  pending at end (still queued); LTE pushes and pulls -> their `Outcome`;
- the relay server: messages it stored -> delivered (to at least one receiver), or, delivered to none,
  replaced unread (by the sender's next message), expired unread (its TTL), lost in a restart (an
  outage), in store at end; from the push and delivery rows as they retire (`cosim.technologies.v2n_tally`);
  with `relay_to_server="messages"`, the messages relays pushed for their senders -> stored, superseded,
  server down;
- relays (Table I, type 3): messages a relay queued for its other technology -> forwarded, superseded,
  stale, over cap, relay left, pending at end;
- application deliveries, by path: (receiver, message) pairs the radios delivered -> delivered (to the
  receiver's knowledge), receiver left, sender left, own message, pending at end (not yet handed over).
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from cosim.metrics import CommMetrics
from radios.outcomes import Outcome

if TYPE_CHECKING:
    from cosim.radio_channel import RadioChannel
    from radios.relay import V2nRelay

PENDING = "pending at end"


def reason_label(reason: str) -> str:
    """A drop reason's name as an accounting entry says it ("QUEUE_FULL" -> "queue full")."""
    return reason.lower().replace("_", " ")


def value_counts(column: np.ndarray) -> dict[object, int]:
    """How often each value occurs, most frequent first (pandas' value_counts order)."""
    return {k: int(v) for k, v in pd.Series(column).value_counts().items()}


def by_count(counts: np.ndarray) -> dict[Outcome, int]:
    """The outcomes that occurred, from their counts by code, most frequent first (ties in `Outcome` order)."""
    order = np.argsort(-counts, kind="stable")
    return {Outcome(int(o)): int(counts[o]) for o in order if counts[o]}


def lte_outcomes(counts: np.ndarray) -> dict[str, int]:
    """LTE sends by `Outcome` label from their counts by code, the pending ones named as every entry names them."""
    return {PENDING if o == Outcome.PENDING else o.label: n for o, n in by_count(counts).items()}


def accounting(channel: RadioChannel, delivered: CommMetrics) -> dict[str, Any]:
    """The accounting of a run on the modelled radios (read once, at its end), with what the application
    made of the pairs it was handed (`delivered`)."""
    sends = {"sent": channel.generated, "to radios": channel.to_radios, "sender left": channel.sender_left,
             PENDING: int(np.count_nonzero(channel.last_send_ns > channel.env.now))}
    transport: dict[str, dict[str, int]] = {}
    for technology in channel.technologies.values():
        transport |= technology.transport()
    relays = {}
    for name, queues in channel.relays.items():
        counts = queues.counts
        relays[name] = {"sent": counts.queued, "forwarded": queues.forwarded, "superseded": counts.superseded,
                        "stale": counts.stale, "over cap": counts.over_cap, "relay left": counts.relay_left,
                        PENDING: queues.pending()}
    outcomes = delivered.outcomes_by_path()
    waiting = channel.waiting_pairs()
    deliveries = {}
    for path in channel.paths:
        name = path.name.lower()
        deliveries[name] = {"sent": int(channel.handed_over[path] + waiting[path]), **outcomes[name],
                            PENDING: int(waiting[path])}
    return {"application_sends": sends, "transport": transport, "relays": relays,
            "application_deliveries": deliveries}


def relay_server_copies(v2n: V2nRelay) -> dict[str, int]:
    """What the relay server made of the messages relays pushed on behalf of their senders (those whose
    push reached it): stored as the sender's newest, superseded (it held that message or a newer one of
    the sender already) or server down."""
    copies = v2n.copies
    return {"sent": sum(copies.values()), "stored": copies[Outcome.DELIVERED],
            "superseded": copies[Outcome.SUPERSEDED], "server down": copies[Outcome.SERVER_DOWN]}


def entries(tree: dict[str, Any], prefix: str = "") -> Iterator[tuple[str, dict[str, int]]]:
    """Every accounting entry (a dict with "sent") of `tree`, with its dotted name."""
    for key, value in tree.items():
        if isinstance(value, dict):
            name = f"{prefix}{key}"
            if "sent" in value:
                yield name, value
            else:
                yield from entries(value, f"{name}.")


def unbalanced(tree: dict[str, Any]) -> list[str]:
    """The entries whose outcomes do not sum to what was sent (empty: every message is accounted for)."""
    return [f"{name}: sent {e['sent']}, outcomes sum to {sum(v for k, v in e.items() if k != 'sent')}"
            for name, e in entries(tree) if e["sent"] != sum(v for k, v in e.items() if k != "sent")]
