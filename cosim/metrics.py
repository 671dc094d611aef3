"""Communication metrics seen from the vehicles: latency by path, age of information, connectivity.

Latency is arrival minus the message's generation timestamp, per (receiver, message). Age of
information is, at each t_u, now minus the timestamp of the latest message a learner holds from
each learner within `neighbour_range_m`. Connectivity: the communication graph (a networkx
DiGraph, sender -> receiver, labelled by the path of the latest fresh message) is sampled every
`graph_every_s`; from it, the share of learner pairs within range that are connected, by path.
Every (receiver, message) pair the channel hands over is either delivered (with its latency) or
dropped with one of `DROP_REASONS`, counted per batch by path.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import networkx as nx
import numpy as np

from cosim.knowledge import Knowledge, Route
from radios.units import NS_PER_MS, s_to_ns

NEIGHBOUR_RANGE_M = 300.0
_PATH_NAMES = [p.name.lower() for p in sorted(Route)]  # by path value
#: Why a delivered pair is not kept, in this precedence: the receiver, then the sender, is no longer a
#: learner (left the road, or never was one), or the message is the receiver's own, come back by a relay.
DROP_REASONS = ("receiver left", "sender left", "own message")


def summary_ms(values_ns: np.ndarray) -> dict[str, float]:
    """Count, mean, median and 95th percentile, in ms, of durations given in ns."""
    if values_ns.size == 0:
        return {"count": 0, "mean_ms": float("nan"), "p50_ms": float("nan"), "p95_ms": float("nan")}
    ms = values_ns / NS_PER_MS
    mean = float(ms.mean())  # before the percentiles reorder `ms` (our own copy) in place
    p50, p95 = np.percentile(ms, [50, 95], overwrite_input=True).tolist()
    return {"count": int(ms.size), "mean_ms": mean, "p50_ms": p50, "p95_ms": p95}


@dataclass
class CommMetrics:
    """Accumulates what the learners received, for the run record."""

    graph_every_s: float = 1.0
    neighbour_range_m: float = NEIGHBOUR_RANGE_M
    _latency: dict[int, list[np.ndarray]] = field(default_factory=lambda: {p.value: [] for p in Route})
    _aoi_ns: list[np.ndarray] = field(default_factory=list)
    _connected: dict[str, list[float]] = field(default_factory=dict)
    _sampled_ns: list[int] = field(default_factory=list)  # when each graph sample was taken
    _next_graph_ns: int = 0
    graphs_sampled: int = 0
    _dropped: np.ndarray = field(default_factory=lambda: np.zeros((len(Route), len(DROP_REASONS)), np.int64))

    def delivered(self, latency_ns: np.ndarray, path: np.ndarray) -> None:
        """Deliveries to learners: one latency and path per (receiver, message)."""
        for p in np.unique(path).tolist():
            self._latency[int(p)].append(latency_ns[path == p])

    def dropped(self, path: np.ndarray, receiver_gone: np.ndarray, sender_gone: np.ndarray) -> None:
        """Pairs handed over but not kept: receiver no longer learning, else sender, else its own message."""
        reason = np.where(receiver_gone, 0, np.where(sender_gone, 1, 2))
        np.add.at(self._dropped, (path, reason), 1)

    def outcomes_by_path(self) -> dict[str, dict[str, int]]:
        """Per path: the pairs delivered and those dropped, by reason."""
        return {_PATH_NAMES[p]: {"delivered": int(sum(v.size for v in self._latency[p])),
                                 **dict(zip(DROP_REASONS, self._dropped[p].tolist(), strict=True))}
                for p in sorted(self._latency)}

    def tick(self, now_ns: int, slots: np.ndarray, nodes: np.ndarray, xy_m: np.ndarray, knowledge: Knowledge,
             freshness_ns: int) -> None:
        """One t_u: age of information over neighbours, and a graph sample when one is due."""
        if slots.size < 2:
            return
        near = np.hypot(*(xy_m[:, None, :] - xy_m[None, :, :]).transpose(2, 0, 1)) <= self.neighbour_range_m
        np.fill_diagonal(near, False)
        ts = knowledge.timestamp_ns[np.ix_(slots, slots)]
        fresh = (ts >= 0) & (now_ns - ts <= freshness_ns) & near
        self._aoi_ns.append((now_ns - ts[fresh]).astype(np.int64))
        if now_ns >= self._next_graph_ns and near.any():
            self._next_graph_ns = now_ns + s_to_ns(self.graph_every_s)
            graph = self.graph(nodes, fresh, knowledge.path[np.ix_(slots, slots)])
            self._sample(graph, nodes, near)
            self._sampled_ns.append(now_ns)

    @staticmethod
    def graph(nodes: np.ndarray, fresh: np.ndarray, path: np.ndarray) -> nx.DiGraph:
        """The communication graph: an edge sender -> receiver per fresh message, with its path."""
        g = nx.DiGraph()
        g.add_nodes_from(nodes.tolist())
        r, s = np.nonzero(fresh)
        names = [_PATH_NAMES[p] for p in path[r, s].tolist()]
        g.add_edges_from((sender, receiver, {"path": name}) for sender, receiver, name
                         in zip(nodes[s].tolist(), nodes[r].tolist(), names, strict=True))
        return g

    def _sample(self, graph: nx.DiGraph, nodes: np.ndarray, near: np.ndarray) -> None:
        r, s = np.nonzero(near)
        pairs = r.size
        by_path: dict[str, int] = {}
        connected = 0
        for sender, receiver in zip(nodes[s].tolist(), nodes[r].tolist(), strict=True):
            edge = graph.get_edge_data(sender, receiver)
            if edge is not None:
                connected += 1
                by_path[edge["path"]] = by_path.get(edge["path"], 0) + 1
        self._connected.setdefault("any", []).append(connected / pairs)
        for name in _PATH_NAMES:
            self._connected.setdefault(name, []).append(by_path.get(name, 0) / pairs)
        self._connected.setdefault("components", []).append(nx.number_weakly_connected_components(graph))
        self.graphs_sampled += 1

    def connectivity_samples(self) -> dict[str, list[float]]:
        """Every graph sample: its time (`time_ns`) and connected shares (`any` and by path)."""
        return {"time_ns": list(self._sampled_ns), **{k: list(v) for k, v in self._connected.items()
                                                      if k != "components"}}

    def to_dict(self) -> dict[str, object]:
        latency = {_PATH_NAMES[p]: summary_ms(np.concatenate(v) if v else np.empty(0))
                   for p, v in self._latency.items()}
        aoi = summary_ms(np.concatenate(self._aoi_ns) if self._aoi_ns else np.empty(0))
        connectivity = {k: float(np.mean(v)) for k, v in self._connected.items()}
        return {"latency_by_path": latency, "age_of_information": aoi,
                "connectivity_within_300m": connectivity, "graphs_sampled": self.graphs_sampled}
