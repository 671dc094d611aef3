"""The edge relay: its server (push/pull store by area, TTL, outages) and its V2N protocol over LTE.

`RelayServer` is pure bookkeeping (`radios.relay.server`); `V2nRelay` carries its pushes and pulls
over an `LteNetwork` and keeps their records (`radios.relay.v2n`).
"""

from radios.relay.server import PullResponse, RelayConfig, RelayServer, StoredMessage, Tile
from radios.relay.v2n import OnBehalf, PullDelivery, V2nRelay

__all__ = ["OnBehalf", "PullDelivery", "PullResponse", "RelayConfig", "RelayServer", "StoredMessage", "Tile",
           "V2nRelay"]
