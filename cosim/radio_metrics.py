"""Radio-level metrics of a vehicle run, from the 802.11p and LTE records (numpy columns, pandas for counts)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from cosim.metrics import summary_ms
from radios.ieee80211p.frames import Reason
from radios.ieee80211p.medium import Medium
from radios.outcomes import Outcome
from radios.relay import V2nRelay


def _counts(column: np.ndarray) -> dict[object, int]:
    """How often each value occurs, most frequent first (pandas' value_counts order)."""
    return {k: int(v) for k, v in pd.Series(column).value_counts().items()}


def ieee80211p_metrics(medium: Medium) -> dict[str, object]:
    """Frames sent and dropped, reception outcomes of (frame, in-range receiver) pairs, PDR, busy ratio."""
    tx = medium.records.transmissions()
    drops = medium.records.drops()
    outcomes = medium.records.outcome_counts()
    in_range = sum(outcomes.values())
    busy = medium.channel_busy_ratio()
    observed = busy["observed_ns"] > 0
    busy_ns, observed_ns = busy["busy_ns"][observed], busy["observed_ns"][observed]
    sent = tx["frame_id"].size
    return {
        "frames_sent": sent,
        "mean_frame_bytes": float(pd.Series(tx["payload_bytes"]).mean()) if sent else 0.0,
        "mac_access_delay": summary_ms(tx["tx_start_ns"] - tx["enqueue_ns"]),
        "frames_dropped": {Reason(int(k)).name: v for k, v in _counts(drops["reason"]).items()},
        "reception_outcomes": outcomes,
        "pdr_in_range": outcomes.get("DECODED", 0) / in_range if in_range else float("nan"),
        "channel_busy_ratio_mean": float(busy_ns.sum() / observed_ns.sum()) if busy_ns.size else 0.0,
    }


def lte_metrics(v2n: V2nRelay) -> dict[str, object]:
    """Push and pull outcomes by reason, uplink latency, pull round trip, message age through the server."""
    pushes = v2n.push_table()
    pulls = v2n.pull_table()
    deliveries = v2n.delivery_table()
    ok = Outcome.DELIVERED.label
    return {
        "pushes": {str(k): v for k, v in _counts(pushes["outcome"]).items()},
        "pulls": {str(k): v for k, v in _counts(pulls["outcome"]).items()},
        "uplink_latency": summary_ms(pushes["uplink_ns"][pushes["outcome"] == ok]),
        "pull_round_trip": summary_ms(pulls["round_trip_ns"][pulls["outcome"] == ok]),
        "message_age_at_delivery": summary_ms(deliveries["age_ns"]),
    }


def radio_metrics(medium: Medium, v2n: V2nRelay) -> dict[str, object]:
    return {"ieee80211p": ieee80211p_metrics(medium), "lte": lte_metrics(v2n)}
