"""LTE V2N as a channel technology: every send pushes the frame to the edge relay server and pulls the
sender's area from it (`radios.relay`), over the cells of `radios.lte`. With `relay_to_server="messages"`
a relay's frame is pushed as its own message and, on behalf of their senders, the messages it piggybacks
(`cosim.appconfig.RELAY_TO_SERVER`)."""

from __future__ import annotations

from typing import Any

import numpy as np
import simpy

from cosim.accounting import by_count, lte_outcomes, relay_server_copies
from cosim.codec import unpiggyback
from cosim.knowledge import Route
from cosim.seeding import component_seed
from cosim.technologies.base import Arrival
from cosim.technologies.v2n_tally import V2nTally
from radios.lte.network import LteNetwork
from radios.relay import OnBehalf, PullDelivery, RelayServer, V2nRelay


class LteV2nTechnology:
    """UEs of one LTE network and the relay server's push/pull protocol over it."""

    route = Route.CELLULAR
    max_payload_bytes = None  # a push (at most ~5 kB here) is one PDCP SDU: 8188 octets at most, TS 36.323 4.3.1

    def __init__(self, env: simpy.Environment, config: Any, seed: int) -> None:
        self.env = env
        self.lte = LteNetwork(env, config.lte, component_seed(seed, "lte"))
        self.v2n = V2nRelay(self.lte, RelayServer(config.relay_server))
        self.v2n.on_deliveries = self._on_pulls
        self._tally = V2nTally(self.v2n)
        self._pulls: list[PullDelivery] = []
        self._sent = {"lte_push": 0, "lte_pull": 0}
        self._on_behalf = config.relay_to_server == "messages"

    def _on_pulls(self, deliveries: list[PullDelivery]) -> None:
        self._pulls.extend(deliveries)

    def add(self, node: int) -> None:
        self.lte.add_ue(node)

    def remove(self, node: int) -> None:
        self.lte.remove_ue(node)

    def set_positions(self, nodes: np.ndarray, xy_m: np.ndarray) -> None:
        self.lte.set_positions(nodes, xy_m)

    def send(self, node: int, payload: bytes) -> None:
        ue = self.lte.ue(node)
        if self._on_behalf:  # `relay_to_server="messages"`: a relay's piggybacks go as their senders' messages
            own, rows, frames = unpiggyback(payload)
            self.v2n.push(ue, own, OnBehalf(rows["sender_id"].astype(np.int64), rows["timestamp_ns"].astype(np.int64),
                                            rows["x_m"].astype(float), rows["y_m"].astype(float), frames))
        else:
            self.v2n.push(ue, payload)
        self.v2n.pull(ue)
        self._sent["lte_push"] += 1
        self._sent["lte_pull"] += 1

    def _arrivals(self, pulls: list[PullDelivery]) -> list[Arrival]:
        return [Arrival(d.payloads, np.array([d.receiver], dtype=np.int64), np.array([d.delivered_ns], dtype=np.int64),
                        d.relayed if self._on_behalf else None) for d in pulls]

    def take(self) -> list[Arrival]:
        self.lte.sync()
        pulls, self._pulls = self._pulls, []
        self._tally.retire()
        return self._arrivals(pulls)

    def waiting(self) -> list[Arrival]:
        self.lte.sync()
        return self._arrivals(self._pulls)

    @property
    def sent(self) -> dict[str, int]:
        return dict(self._sent)

    def transport(self) -> dict[str, dict[str, int]]:
        """Pushes and pulls by `Outcome`, and what became of every message the relay server stored."""
        tally = self._tally.read()
        return {"lte_pushes": {"sent": self._sent["lte_push"], **lte_outcomes(tally.push_outcomes)},
                "lte_pulls": {"sent": self._sent["lte_pull"], **lte_outcomes(tally.pull_outcomes)},
                "relay_server": tally.fates.counts(self.env.now),
                **({"relay_server_copies": relay_server_copies(self.v2n)} if self._on_behalf else {})}

    def metrics(self) -> dict[str, object]:
        """Push and pull outcomes by reason, uplink latency, pull round trip, message age through the server."""
        tally = self._tally.read()
        return {
            "pushes": {o.label: n for o, n in by_count(tally.push_outcomes).items()},
            "pulls": {o.label: n for o, n in by_count(tally.pull_outcomes).items()},
            "uplink_latency": tally.uplink.summary_ms(),
            "pull_round_trip": tally.round_trip.summary_ms(),
            "message_age_at_delivery": self.v2n.deliveries.ages().summary_ms(),
        }
