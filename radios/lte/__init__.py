"""LTE V2N access: cells, uplink SR/grant/PUSCH timing, RB scheduling, HARQ, backhaul, downlink.

The public entry points are `LteConfig`, `LteNetwork` (with `add_ue`, `remove_ue`, `set_positions`,
`send_up`, `send_down`) and the `Endpoint` it reports to; see `radios.lte.network`. It carries
payloads of given sizes: what they mean (the relay's push and pull) is `radios.relay`'s.
"""

from radios.lte.config import LteConfig
from radios.lte.network import (
           Endpoint,
           LteInterface,
           LteNetwork,
           expected_downlink_ms,
           expected_uplink_ms,
)

__all__ = ["Endpoint", "LteConfig", "LteInterface", "LteNetwork", "expected_downlink_ms", "expected_uplink_ms"]
