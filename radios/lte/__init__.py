"""LTE V2N access: cells, uplink SR/grant/PUSCH timing, RB scheduling, HARQ, backhaul, downlink.

The public entry points are `LteConfig`, `LteNetwork` (with `add_ue`, `remove_ue`, `set_positions`)
and the `LteInterface` it returns (`push`, `pull`); see `radios.lte.network`.
"""

from radios.lte.config import LteConfig
from radios.lte.network import (
           LteInterface,
           LteNetwork,
           PullDelivery,
           expected_downlink_ms,
           expected_uplink_ms,
)

__all__ = ["LteConfig", "LteInterface", "LteNetwork", "PullDelivery", "expected_downlink_ms",
           "expected_uplink_ms"]
