"""The relay's V2N protocol over LTE: a vehicle pushes its message to the relay server and pulls its area.

Algorithm 1's PushMessageToCloud and PullCellularVehicle. A push carries the message's bytes uplink as
one payload of its size; at the server it is stored under the tile of the position it was sent from
(`RelayServer.store`). A relay's push may also carry messages on behalf of their senders, each with a
message header; the server stores each as its sender's (counted in `copies` by `Outcome`). A pull carries
a request of `RelayConfig.request_bytes` uplink; the server answers it at once with the fresh messages of
the puller's area (`RelayServer.serve`) and the response
(`PullResponse.size_bytes`: header, messages and their headers) goes back downlink. The LTE layer
(`radios.lte.network`) only carries the payloads and reports when each arrived or why it was lost;
this module turns those reports into one record per push and per pull (exact times, an `Outcome`)
and one row per delivered message.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from radios.lte.link import Sdu
from radios.lte.network import LteInterface, LteNetwork
from radios.outcomes import Outcome
from radios.records import UNSET, Table
from radios.relay import deliveries, entries
from radios.relay.server import PullResponse, RelayServer, StoredMessage

_PUSH, _PULL = 0, 1

# Pushes and pulls share their uplink columns, so the uplink reports write either table alike.
_COMMON = ("node", "cell", "outcome", "end_ns", "enb_ns", "ul_retx")
PUSH_COLUMNS = (*_COMMON, "push_ns", "size_bytes", "server_ns")
PULL_COLUMNS = (*_COMMON, "pull_ns", "served_ns", "dl_enb_ns", "delivered_ns", "dl_retx", "n_messages",
                "response_bytes")
DELIVERY_COLUMNS = deliveries.COLUMNS


@dataclass(frozen=True, eq=False)
class OnBehalf:
    """The messages a relay pushes for their senders: each one's sender, when it generated the message and
    where from (the server stores it there), and its bytes."""

    senders: np.ndarray
    generated_ns: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    payloads: list[bytes]


NO_COPIES = OnBehalf(*(np.zeros(0, dtype=np.int64),) * 2, *(np.zeros(0),) * 2, [])


class PullDelivery(NamedTuple):
    """A pull response as the vehicle receives it: the pull's times and the response it carried."""

    receiver: int
    pull_id: int
    pull_ns: int
    served_ns: int
    delivered_ns: int
    response: PullResponse

    @property
    def payloads(self) -> list[bytes]:
        """The carried messages' bytes."""
        return self.response.payloads

    @property
    def relayed(self) -> np.ndarray:
        """Per carried message: whether a relay pushed it on its sender's behalf."""
        return self.response.rows[:, entries.SERVED_RELAYED_BY] >= 0

    @property
    def messages(self) -> list[StoredMessage]:
        """The carried messages, one `StoredMessage` each."""
        return self.response.messages()


class V2nRelay:
    """Push and pull between the UEs of one LTE network and one relay server; the network's endpoint.

    `on_deliveries(list[PullDelivery])` gets every response delivered at one instant;
    `on_delivery[ue](PullDelivery)` (per interface) gets each of that UE's, before the batch.
    """

    def __init__(self, lte: LteNetwork, server: RelayServer) -> None:
        self.lte = lte
        self.server = server
        lte.endpoint = self
        self.on_deliveries: Callable[[list[PullDelivery]], None] | None = None
        self.on_delivery: dict[LteInterface, Callable[[PullDelivery], None]] = {}
        self._request_bytes = server.config.request_bytes
        self.pushes = Table(*PUSH_COLUMNS)
        self.pulls = Table(*PULL_COLUMNS)
        self._delivered = deliveries.DeliveryRows(server.config.record_deliveries)
        self._tables = (self.pushes, self.pulls)
        self._message_header_bytes = server.config.message_header_bytes
        self._copies = np.zeros(len(Outcome), dtype=np.int64)

    @property
    def copies(self) -> Counter[Outcome]:
        """What the server made of the messages pushed on behalf of their senders that reached it."""
        return Counter({Outcome(code): n for code, n in enumerate(self._copies.tolist()) if n})

    # -- the vehicle's side -----------------------------------------------------------------------
    def push(self, ue: LteInterface, message: bytes, on_behalf: OnBehalf = NO_COPIES) -> int:
        """Send `message` (the latest awareness message) to the relay server, with the messages a relay
        pushes for their senders (each with its message header); returns the push id."""
        now = self.lte.sync()
        copies = on_behalf.payloads
        size = len(message) + self._message_header_bytes * len(copies) + sum(map(len, copies))
        rec = self.pushes.add((ue.node_id, ue.cell, Outcome.PENDING, UNSET, UNSET, 0, now, size, UNSET))
        tile = self.server.tile_of(ue.x_m, ue.y_m)
        self.lte.send_up(ue, size, (_PUSH, rec, tile, message, on_behalf))
        return rec

    def pull(self, ue: LteInterface) -> int:
        """Ask the server for the fresh messages of `ue`'s area; returns the pull id."""
        now = self.lte.sync()
        rec = self.pulls.add((ue.node_id, ue.cell, Outcome.PENDING, UNSET, UNSET, 0, now, UNSET, UNSET, UNSET,
                              0, 0, 0))
        tile = self.server.tile_of(ue.x_m, ue.y_m)
        self.lte.send_up(ue, self._request_bytes, (_PULL, rec, tile, b"", NO_COPIES))
        return rec

    # -- the LTE network's reports (radios.lte.network.Endpoint) ----------------------------------
    def uplink_lost(self, sdu: Sdu, t_ns: int, outcome: Outcome) -> None:
        kind, rec = sdu.tag[0], sdu.tag[1]  # type: ignore[index]
        self._tables[kind].set(rec, outcome=outcome, end_ns=t_ns, ul_retx=sdu.retx)

    def uplink_arrived(self, sdu: Sdu, arrival_ns: int) -> None:
        """At the server: a push is stored, a pull served."""
        kind, rec, tile, message, on_behalf = sdu.tag  # type: ignore[misc]
        ue: LteInterface = sdu.ue  # type: ignore[assignment]
        if kind == _PUSH:
            outcome = self.server.store(ue.node_id, tile, sdu.created_ns, arrival_ns, message)
            server_ns = UNSET if outcome == Outcome.SERVER_DOWN else arrival_ns
            self.pushes.set(rec, enb_ns=sdu.decoded_ns, ul_retx=sdu.retx, server_ns=server_ns, outcome=outcome,
                            end_ns=arrival_ns)
            if on_behalf.payloads:
                outcomes = self.server.store_copies(on_behalf.senders, on_behalf.x_m, on_behalf.y_m,
                                                    on_behalf.generated_ns, arrival_ns, on_behalf.payloads,
                                                    ue.node_id)
                self._copies += np.bincount(outcomes, minlength=len(Outcome))
            return
        response = self.server.serve(ue.node_id, tile, arrival_ns)
        if response is None:
            self.pulls.set(rec, enb_ns=sdu.decoded_ns, ul_retx=sdu.retx, outcome=Outcome.SERVER_DOWN,
                           end_ns=arrival_ns)
            return
        t_enb = self.lte.send_down(ue, response.size_bytes, (rec, response, sdu.created_ns, arrival_ns), arrival_ns)
        if t_enb is None:  # lost at once (reported to downlink_lost)
            self.pulls.set(rec, enb_ns=sdu.decoded_ns, ul_retx=sdu.retx, served_ns=arrival_ns)
        else:
            self.pulls.set(rec, enb_ns=sdu.decoded_ns, ul_retx=sdu.retx, served_ns=arrival_ns, dl_enb_ns=t_enb,
                           n_messages=response.count, response_bytes=response.size_bytes)

    def downlink_lost(self, sdu: Sdu, t_ns: int, outcome: Outcome) -> None:
        self.pulls.set(sdu.tag[0], dl_retx=sdu.retx, outcome=outcome, end_ns=t_ns)  # type: ignore[index]

    def downlink_arrived(self, sdus: list[Sdu], now_ns: int) -> None:
        """The responses the UEs decoded at `now_ns`: recorded, then handed to the callbacks."""
        delivered = []
        for sdu in sdus:
            rec, response, pull_ns, served_ns = sdu.tag  # type: ignore[misc]
            ue: LteInterface = sdu.ue  # type: ignore[assignment]
            delivery = PullDelivery(ue.node_id, rec, pull_ns, served_ns, now_ns, response)
            self.pulls.set(rec, dl_retx=sdu.retx, delivered_ns=now_ns, outcome=Outcome.DELIVERED, end_ns=now_ns)
            self._delivered.add(ue.node_id, rec, served_ns, pull_ns, now_ns, response.rows)
            callback = self.on_delivery.get(ue)
            if callback is not None:
                callback(delivery)
            delivered.append(delivery)
        if self.on_deliveries is not None:
            self.on_deliveries(delivered)

    # -- records ----------------------------------------------------------------------------------
    @property
    def deliveries(self) -> deliveries.DeliveryRows:
        """One row per delivered message (`DELIVERY_COLUMNS`), read like a `Table`; with the server's
        `record_deliveries=False`, only each row's age and the messages that reached someone."""
        return self._delivered

    def push_table(self) -> dict[str, np.ndarray]:
        """One row per push (columns for `pandas.DataFrame`); adds `uplink_ns` = server - push."""
        self.lte.expire()
        table = self.pushes.to_columns()
        table["uplink_ns"] = np.where(table["server_ns"] >= 0, table["server_ns"] - table["push_ns"], UNSET)
        return table

    def pull_table(self) -> dict[str, np.ndarray]:
        """One row per pull; adds `round_trip_ns` = delivered - pull."""
        self.lte.expire()
        table = self.pulls.to_columns()
        done = table["delivered_ns"] >= 0
        table["round_trip_ns"] = np.where(done, table["delivered_ns"] - table["pull_ns"], UNSET)
        return table

    def delivery_table(self) -> dict[str, np.ndarray]:
        """One row per delivered message: its times, plus uplink, server wait, downlink and age (ns)."""
        table = self._delivered.to_columns()
        table["uplink_ns"] = table["server_ns"] - table["push_ns"]
        table["server_wait_ns"] = table["served_ns"] - table["server_ns"]
        table["downlink_ns"] = table["delivered_ns"] - table["served_ns"]
        table["age_ns"] = table["delivered_ns"] - table["push_ns"]
        return table
