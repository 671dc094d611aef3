"""Radio-level metrics of a vehicle run, from the 802.11p and LTE records (pandas at the end of the run)."""

from __future__ import annotations

import pandas as pd

from cosim.metrics import summary_ms
from radios.ieee80211p.frames import Reason
from radios.ieee80211p.medium import Medium
from radios.lte.network import LteNetwork
from radios.outcomes import Outcome


def _percentiles_ms(values_ns: pd.Series) -> dict[str, float]:
    return summary_ms(values_ns.to_numpy(dtype=float))


def ieee80211p_metrics(medium: Medium) -> dict[str, object]:
    """Frames sent and dropped, reception outcomes of (frame, in-range receiver) pairs, PDR, busy ratio."""
    tx = pd.DataFrame(medium.records.transmissions())
    drops = pd.DataFrame(medium.records.drops())
    outcomes = medium.records.outcome_counts()
    in_range = sum(outcomes.values())
    busy = pd.DataFrame(medium.channel_busy_ratio())
    busy = busy[busy["observed_ns"] > 0]
    return {
        "frames_sent": len(tx),
        "mean_frame_bytes": float(tx["payload_bytes"].mean()) if len(tx) else 0.0,
        "mac_access_delay": _percentiles_ms(tx["tx_start_ns"] - tx["enqueue_ns"]) if len(tx) else
        _percentiles_ms(pd.Series(dtype=float)),
        "frames_dropped": {Reason(int(k)).name: int(v) for k, v in drops["reason"].value_counts().items()}
        if len(drops) else {},
        "reception_outcomes": outcomes,
        "pdr_in_range": outcomes.get("DECODED", 0) / in_range if in_range else float("nan"),
        "channel_busy_ratio_mean": float(busy["busy_ns"].sum() / busy["observed_ns"].sum()) if len(busy) else 0.0,
    }


def lte_metrics(lte: LteNetwork) -> dict[str, object]:
    """Push and pull outcomes by reason, uplink latency, pull round trip, message age through the server."""
    pushes = pd.DataFrame(lte.push_table())
    pulls = pd.DataFrame(lte.pull_table())
    deliveries = pd.DataFrame(lte.delivery_table())

    def outcomes(table: pd.DataFrame) -> dict[str, int]:
        if table.empty:
            return {}
        return {str(k): int(v) for k, v in table["outcome"].value_counts().items()}

    ok = Outcome.DELIVERED.label
    return {
        "pushes": outcomes(pushes),
        "pulls": outcomes(pulls),
        "uplink_latency": _percentiles_ms(pushes.loc[pushes["outcome"] == ok, "uplink_ns"]) if len(pushes)
        else _percentiles_ms(pd.Series(dtype=float)),
        "pull_round_trip": _percentiles_ms(pulls.loc[pulls["outcome"] == ok, "round_trip_ns"]) if len(pulls)
        else _percentiles_ms(pd.Series(dtype=float)),
        "message_age_at_delivery": _percentiles_ms(deliveries["age_ns"]) if len(deliveries)
        else _percentiles_ms(pd.Series(dtype=float)),
    }


def radio_metrics(medium: Medium, lte: LteNetwork) -> dict[str, object]:
    return {"ieee80211p": ieee80211p_metrics(medium), "lte": lte_metrics(lte)}
