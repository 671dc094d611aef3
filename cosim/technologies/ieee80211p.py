"""IEEE 802.11p broadcast (V2V) as a channel technology: EDCA frames on one shared medium."""

from __future__ import annotations

from typing import Any

import numpy as np
import simpy

from cosim.accounting import PENDING, reason_label
from cosim.knowledge import Route
from cosim.seeding import component_seed
from cosim.technologies.base import Arrival
from radios.ieee80211p.constants import MAX_PAYLOAD_BYTES
from radios.ieee80211p.frames import AccessCategory
from radios.ieee80211p.medium import Medium


class Ieee80211pTechnology:
    """Each awareness frame broadcast with its access category's CSMA/CA; a newer one replaces a queued one."""

    route = Route.DIRECT_80211P
    max_payload_bytes = MAX_PAYLOAD_BYTES  # IEEE 802.11-2016 9.2.4.7: an MSDU of 2304 octets, LLC/SNAP included

    def __init__(self, env: simpy.Environment, config: Any, seed: int) -> None:
        self.medium = Medium(env, component_seed(seed, "ieee80211p"), config.ieee80211p)
        self._ac = AccessCategory[config.access_category]
        self._frames: list[Arrival] = []
        self._sent = 0
        self._collect()  # from now on the medium keeps its deliveries for `take`

    def _collect(self) -> None:
        """The frames decoded since the last look, as arrivals at their exact reception ends."""
        self._frames += [Arrival([frame.payload], ids, rx_end_ns)
                         for frame, ids, _power_dbm, rx_end_ns in self.medium.take_deliveries()]

    def add(self, node: int) -> None:
        self.medium.add_radio(node)

    def remove(self, node: int) -> None:
        self.medium.remove_radio(node)

    def set_positions(self, nodes: np.ndarray, xy_m: np.ndarray) -> None:
        self.medium.set_positions(nodes, xy_m)

    def send(self, node: int, payload: bytes) -> None:
        self.medium.radio(node).send(payload, self._ac, replace_key="awareness")
        self._sent += 1

    def take(self) -> list[Arrival]:
        self._collect()
        frames, self._frames = self._frames, []
        return frames

    def waiting(self) -> list[Arrival]:
        self._collect()
        return list(self._frames)

    @property
    def sent(self) -> dict[str, int]:
        return {"80211p": self._sent}

    def transport(self) -> dict[str, dict[str, int]]:
        """Frames handed to the MAC: on air, dropped by `Reason` (IEEE 802.11 EDCA queues), still queued."""
        records = self.medium.records
        return {"ieee80211p_frames": {"sent": self._sent, "on air": records.frames_on_air,
                                      **{reason_label(k): v for k, v in records.drop_counts().items()},
                                      PENDING: self.medium.queued_frames()}}

    def metrics(self) -> dict[str, object]:
        """Frames sent and dropped, reception outcomes of (frame, in-range receiver) pairs, PDR, busy ratio."""
        medium, records = self.medium, self.medium.records
        outcomes = records.outcome_counts()
        in_range = sum(outcomes.values())
        busy = medium.channel_busy_ratio()
        observed = busy["observed_ns"] > 0
        busy_ns, observed_ns = busy["busy_ns"][observed], busy["observed_ns"][observed]
        sent = records.frames_on_air
        return {
            "frames_sent": sent,
            "mean_frame_bytes": records.bytes_on_air / sent if sent else 0.0,
            "mac_access_delay": records.access_delay().summary_ms(),
            "frames_dropped": records.drop_counts(),
            "reception_outcomes": outcomes,
            "pdr_in_range": outcomes.get("DECODED", 0) / in_range if in_range else float("nan"),
            "channel_busy_ratio_mean": float(busy_ns.sum() / observed_ns.sum()) if busy_ns.size else 0.0,
        }
