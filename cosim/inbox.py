"""What the learners received: the channel's deliveries kept in their knowledge table (step 4's input).

Each batch of (receiver, message) pairs is kept once per pair for the communication metrics (its latency,
or why it was dropped) and once per (receiver, sender) cell for the knowledge table: only the newest message
of a cell is read further, so a message that reached a receiver along many paths costs one write.
"""

from __future__ import annotations

import numpy as np

from cosim.channels import Deliveries
from cosim.fedavg import FleetFederation
from cosim.fleet import FleetRegistry
from cosim.knowledge import FIELDS, Knowledge
from cosim.metrics import CommMetrics


class Inbox:
    """Stores deliveries in the fleet's knowledge, the received Q-tables for QAvg, and counts every pair."""

    def __init__(self, fleet: FleetRegistry, knowledge: Knowledge, federation: FleetFederation,
                 comm_metrics: CommMetrics) -> None:
        self.fleet = fleet
        self.knowledge = knowledge
        self.federation = federation
        self.comm_metrics = comm_metrics

    def deliver(self, deliveries: list[Deliveries]) -> None:
        """Store what the channel delivered, in its order."""
        for d in deliveries:
            self._store(d)

    def _store(self, d: Deliveries) -> None:
        """Keep what these pairs brought in the receivers' knowledge (and their Q-tables for QAvg).

        Messages from or to vehicles no longer learning are not kept, nor a
        vehicle's own message coming back to it (through a relay); each such pair is counted with its
        reason (`CommMetrics.dropped`), the kept ones with their latency.
        """
        messages, q, message, arrival_ns, path = d.messages.rows, d.messages.q, d.row, d.arrival_ns, d.path
        receivers = self.fleet.slots_of(d.receiver)
        senders = self.fleet.slots_of(messages["sender_id"])[message]
        keep = (receivers >= 0) & (senders >= 0) & (receivers != senders)
        if not keep.all():
            lost = ~keep
            self.comm_metrics.dropped(path[lost], receivers[lost] < 0, senders[lost] < 0)
            receivers, senders, message, arrival_ns, path = (receivers[keep], senders[keep], message[keep],
                                                             arrival_ns[keep], path[keep])
        if not receivers.size:
            return
        timestamp_ns = messages["timestamp_ns"][message]
        self.comm_metrics.delivered(arrival_ns - timestamp_ns, path)
        # Only what the table keeps is read further: the newest message per (receiver, sender).
        new = self.knowledge.newest(receivers, senders, timestamp_ns)
        row = message[new]
        self.knowledge.write(receivers[new], senders[new], timestamp_ns[new], arrival_ns[new], messages["road"][row],
                             path[new], np.stack([messages[name][row] for name in FIELDS]))
        self.federation.received(receivers, message, q)
