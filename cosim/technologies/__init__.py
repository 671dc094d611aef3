"""Radio technologies as the channel sees them, and their registry.

A technology carries opaque payloads between nodes (integer ids with positions pushed to it) and
reports what arrived: `cosim.radio_channel` routes each learner's frame over the technologies of its
OBU type (`cosim.obu.OBU_TECHNOLOGIES`) and relays between them. IEEE 802.11p broadcast and LTE V2N
through the edge relay server are registered here; a new one (e.g. C-V2X sidelink) is a package under
`radios/` plus a class with this face, registered with `register_technology`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import simpy

from cosim.technologies.base import Arrival, RadioTechnology
from cosim.technologies.ieee80211p import Ieee80211pTechnology
from cosim.technologies.lte import LteV2nTechnology

__all__ = ["TECHNOLOGIES", "Arrival", "RadioTechnology", "TechnologyKind", "register_technology"]

#: (env, the communication config `cosim.appconfig.CommConfig`, the run's seed) -> the technology.
TechnologyFactory = Callable[[simpy.Environment, Any, int], RadioTechnology]


@dataclass(frozen=True)
class TechnologyKind:
    """A registered technology: how to build it, and the key of its metrics in a run's record."""

    factory: TechnologyFactory
    metrics_key: str


#: name -> kind, in the order the channel serves them (sends, deliveries, metrics).
TECHNOLOGIES: dict[str, TechnologyKind] = {}


def register_technology(name: str, factory: TechnologyFactory, metrics_key: str) -> None:
    """Add a technology that OBU types (`cosim.obu.OBU_TECHNOLOGIES`) may then carry."""
    if name in TECHNOLOGIES:
        raise ValueError(f"radio technology {name!r} is already registered")
    TECHNOLOGIES[name] = TechnologyKind(factory, metrics_key)


register_technology("80211p", Ieee80211pTechnology, "ieee80211p")
register_technology("lte", LteV2nTechnology, "lte")
