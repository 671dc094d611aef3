"""Communication metrics seen from the vehicles: latency by path, age of information, connectivity.

Latency is arrival minus the message's generation timestamp, per (receiver, message). Age of
information is, at each t_u, now minus the timestamp of the latest message a learner holds from
each learner within `neighbour_range_m`. Connectivity: the communication graph (sender -> receiver
for each fresh latest message, labelled by its path: the `fresh` matrix of `tick`) is sampled every
`graph_every_s`; from it, the share of learner pairs within range that are connected, by path, and
the number of its weakly connected components. Every (receiver, message) pair the channel hands
over is either delivered (with its latency) or dropped with one of `DROP_REASONS`, counted per batch
by path. Latencies and ages are summarised as they come (`radios.durations.DurationSummary`), not kept.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cosim.knowledge import Knowledge, Route
from radios.durations import DurationSummary
from radios.units import s_to_ns

NEIGHBOUR_RANGE_M = 300.0
_PATH_NAMES = [p.name.lower() for p in sorted(Route)]  # by path value
#: Why a delivered pair is not kept, in this precedence: the receiver, then the sender, is no longer a
#: learner (left the road, or never was one), or the message is the receiver's own, come back by a relay.
DROP_REASONS = ("receiver left", "sender left", "own message")


def weakly_connected_components(edges: np.ndarray) -> int:
    """How many weakly connected components the directed graph with adjacency matrix `edges` (n x n,
    bool) has: every node takes the smallest label among its own and its neighbours' (either direction)
    until no label changes; then each component carries the smallest index in it."""
    linked = edges | edges.T
    label = np.arange(len(linked))
    while True:
        smallest = np.minimum(label, np.where(linked, label, len(linked)).min(axis=1))
        if np.array_equal(smallest, label):
            return int(np.unique(label).size)
        label = smallest


@dataclass
class CommMetrics:
    """Accumulates what the learners received, for the run record."""

    graph_every_s: float = 1.0
    neighbour_range_m: float = NEIGHBOUR_RANGE_M
    _latency: dict[int, DurationSummary] = field(default_factory=lambda: {p.value: DurationSummary() for p in Route})
    _aoi: DurationSummary = field(default_factory=DurationSummary)
    _connected: dict[str, list[float]] = field(default_factory=dict)
    _sampled_ns: list[int] = field(default_factory=list)  # when each graph sample was taken
    _next_graph_ns: int = 0
    graphs_sampled: int = 0
    _dropped: np.ndarray = field(default_factory=lambda: np.zeros((len(Route), len(DROP_REASONS)), np.int64))

    def delivered(self, latency_ns: np.ndarray, path: np.ndarray) -> None:
        """Deliveries to learners: one latency and path per (receiver, message)."""
        for p in np.unique(path).tolist():
            self._latency[int(p)].add(latency_ns[path == p])

    def dropped(self, path: np.ndarray, receiver_gone: np.ndarray, sender_gone: np.ndarray) -> None:
        """Pairs handed over but not kept: receiver no longer learning, else sender, else its own message."""
        reason = np.where(receiver_gone, 0, np.where(sender_gone, 1, 2))
        np.add.at(self._dropped, (path, reason), 1)

    def outcomes_by_path(self) -> dict[str, dict[str, int]]:
        """Per path: the pairs delivered and those dropped, by reason."""
        return {_PATH_NAMES[p]: {"delivered": self._latency[p].count,
                                 **dict(zip(DROP_REASONS, self._dropped[p].tolist(), strict=True))}
                for p in sorted(self._latency)}

    def tick(self, now_ns: int, slots: np.ndarray, xy_m: np.ndarray, knowledge: Knowledge,
             freshness_ns: int) -> None:
        """One t_u: age of information over neighbours, and a graph sample when one is due."""
        if slots.size < 2:
            return
        near = np.hypot(*(xy_m[:, None, :] - xy_m[None, :, :]).transpose(2, 0, 1)) <= self.neighbour_range_m
        np.fill_diagonal(near, False)
        ts = knowledge.timestamp_ns[np.ix_(slots, slots)]
        fresh = (ts >= 0) & (now_ns - ts <= freshness_ns) & near
        self._aoi.add(now_ns - ts[fresh])
        if now_ns >= self._next_graph_ns and near.any():
            self._next_graph_ns = now_ns + s_to_ns(self.graph_every_s)
            self._sample(fresh, knowledge.path[np.ix_(slots, slots)], near)
            self._sampled_ns.append(now_ns)

    def _sample(self, fresh: np.ndarray, path: np.ndarray, near: np.ndarray) -> None:
        """One sample of the communication graph (edge sender -> receiver per fresh message, `fresh[r, s]`,
        labelled by its path): the share of the ordered pairs within range that it connects, in all and
        by path, and its number of weakly connected components."""
        pairs = int(np.count_nonzero(near))
        by_path = np.bincount(path[fresh], minlength=len(_PATH_NAMES)).tolist()  # `fresh` lies within `near`
        self._connected.setdefault("any", []).append(int(np.count_nonzero(fresh)) / pairs)
        for name, connected in zip(_PATH_NAMES, by_path, strict=True):
            self._connected.setdefault(name, []).append(connected / pairs)
        self._connected.setdefault("components", []).append(weakly_connected_components(fresh))
        self.graphs_sampled += 1

    def connectivity_samples(self) -> dict[str, list[float]]:
        """Every graph sample: its time (`time_ns`) and connected shares (`any` and by path)."""
        return {"time_ns": list(self._sampled_ns), **{k: list(v) for k, v in self._connected.items()
                                                      if k != "components"}}

    def to_dict(self) -> dict[str, object]:
        latency = {_PATH_NAMES[p]: v.summary_ms() for p, v in self._latency.items()}
        aoi = self._aoi.summary_ms()
        connectivity = {k: float(np.mean(v)) for k, v in self._connected.items()}
        return {"latency_by_path": latency, "age_of_information": aoi,
                "connectivity_within_300m": connectivity, "graphs_sampled": self.graphs_sampled}
