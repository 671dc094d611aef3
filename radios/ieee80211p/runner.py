"""The channel core's arrays and the calls into it: advance to a time, queue a frame, make room.

The core (`core`, `access`) stops when its rings, heap or pre-drawn numbers could overflow at the next
event; `advance` then grows or refills them and lets it go on, so a run's results do not depend on the
sizes chosen here. Fading factors are drawn in blocks per distance group (`Chain.random_factors`), backoff
uniforms in blocks, each from its own generator.
"""

from __future__ import annotations

import numpy as np

from radios.ieee80211p import core, state
from radios.ieee80211p.constants import EDCA_PARAMETERS
from radios.propagation.chain import Chain

BLOCK = 1 << 16  # fading factors per group, and backoff uniforms, drawn at a time
GROUPS = 2  # distance groups of the fading factors


class CoreRunner:
    """Owns the core's arrays; the medium reads them between calls."""

    def __init__(self, n_stations: int, queue_length: int, tx_mw: float, sensitivity_mw: float,
                 cca_threshold_mw: float, chain: Chain, fading_rng: np.random.Generator,
                 backoff_rng: np.random.Generator) -> None:
        self.st = state.stations(n_stations)
        self.counters = state.counters(n_stations)
        self.queues = np.zeros((n_stations, len(EDCA_PARAMETERS), queue_length), state.QUEUED)
        self.row_of = np.full(n_stations, -1, np.int64)
        self.heap = np.zeros(1024, state.EVENT)
        self.txs = np.zeros(256, state.TRANSMISSION)
        self.rx = np.zeros(1 << 14, state.RECEPTION)
        self.near = np.zeros((0, 0), state.NEAR)
        self.near_count = np.zeros(0, np.int64)
        self.meta = np.zeros(1, state.META)
        m = self.meta[0]
        m["tx_mw"], m["sensitivity_mw"], m["cca_threshold_mw"] = tx_mw, sensitivity_mw, cca_threshold_mw
        self._chain, self._fading_rng, self._backoff_rng = chain, fading_rng, backoff_rng
        self.fading = np.ones((GROUPS, BLOCK))
        self.fading_used = np.zeros(GROUPS, np.int64)  # per group, the factors taken from its block
        self.backoffs, self.backoff_cw = np.zeros(0), np.zeros(0, np.int64)
        self._fixed_windows: list[int] | None = None
        self._logged_draws = 0
        self._refill_fading()
        self._refill_backoffs()

    def run(self, until_ns: int, earliest: bool, station: int = -1, ac: int = 0, frame_id: int = 0,
            airtime_ns: int = 0) -> int:
        """Advance the core to until_ns, first queueing a frame at `station` there if >= 0 (the caller has
        checked its queue's bound); returns when the medium must look again (`core.next_wake_ns`, -1: never)."""
        while True:
            code, queued, wake = _direct(core.run)(
                self.st, self.counters, self.queues, self.heap, self.meta, self.txs, self.rx, self.near,
                self.near_count, self.row_of, self.fading, self.fading_used, self.backoffs, self.backoff_cw,
                until_ns, station, ac, frame_id, airtime_ns, earliest)
            station = -1 if queued else station
            if code == core.DONE:
                self._log_windows()
                return wake
            self._make_room()

    def latest_ns(self) -> int:
        """The latest event the core knows of, without running it (-1: none ahead)."""
        return int(_direct(core.next_wake_ns)(self.heap, self.meta, self.txs, False))

    def fix_backoffs(self, slots: list[int]) -> list[int]:
        """Draw these backoffs (slot counts) in order instead of uniform ones; returns the list that gets
        the contention window of every draw made from then on (a test's handle on channel access)."""
        self._log_windows()
        self.backoffs, self.backoff_cw = np.array(slots, float), np.zeros(len(slots), np.int64)
        m = self.meta[0]
        m["fixed_backoffs"], m["backoff_used"], m["backoff_size"] = True, 0, len(slots) + 8
        self.backoffs = np.pad(self.backoffs, (0, 8), constant_values=np.nan)
        self.backoff_cw = np.pad(self.backoff_cw, (0, 8))
        self._fixed_windows, self._logged_draws = [], 0
        return self._fixed_windows

    def grow(self, n_stations: int) -> None:
        old = self.st.size
        self.st = state.grown(self.st, n_stations, state.stations(n_stations))
        self.counters = state.grown(self.counters, n_stations, state.counters(n_stations))
        self.queues = np.concatenate((self.queues, np.zeros((n_stations - old, *self.queues.shape[1:]),
                                                             state.QUEUED)))
        self.row_of = np.pad(self.row_of, (0, n_stations - old), constant_values=-1)

    def _make_room(self) -> None:
        m = self.meta[0]
        n = self.near.shape[1]
        if m["heap_size"] + 4 * self.near.shape[0] + 8 > self.heap.size:
            self.heap = np.concatenate((self.heap, np.zeros(max(self.heap.size, 4 * n + 64), state.EVENT)))
        if m["next_tx"] - m["oldest_tx"] >= self.txs.size:
            self.txs = state.regrown_ring(self.txs, int(m["oldest_tx"]), int(m["next_tx"]), 2 * self.txs.size)
        size = self.rx.size
        while m["next_row"] + n - m["oldest_row"] > size:
            size *= 2
        if size > self.rx.size:
            self.rx = state.regrown_ring(self.rx, int(m["oldest_row"]), int(m["next_row"]), size)
        if self.fading_used.max() + n > m["fading_size"]:
            self._refill_fading()
        if m["backoff_used"] + 8 > m["backoff_size"]:
            self._refill_backoffs()

    def _refill_fading(self) -> None:
        m = self.meta[0]
        size = max(BLOCK, 2 * self.near.shape[1])
        if self._chain.has_random:
            self.fading = np.stack([self._chain.random_factors(g, size, self._fading_rng) for g in range(GROUPS)])
        self.fading_used[:] = 0
        m["fading_size"] = size

    def _refill_backoffs(self) -> None:
        m = self.meta[0]
        if m["fixed_backoffs"]:
            raise IndexError("the fixed backoffs given are used up")
        self._log_windows()
        self.backoffs, self.backoff_cw = self._backoff_rng.random(BLOCK), np.zeros(BLOCK, np.int64)
        m["backoff_used"], m["backoff_size"] = 0, BLOCK
        self._logged_draws = 0

    def _log_windows(self) -> None:
        if self._fixed_windows is None:
            return
        used = int(self.meta[0]["backoff_used"])
        self._fixed_windows.extend(self.backoff_cw[self._logged_draws:used].tolist())
        self._logged_draws = used


def generators(rng: np.random.SeedSequence | np.random.Generator, n: int) -> list[np.random.Generator]:
    """Independent generators, one per purpose, from the seed sequence or generator given."""
    if isinstance(rng, np.random.SeedSequence):
        return [np.random.default_rng(s) for s in rng.spawn(n)]
    return rng.spawn(n)


_ENTRY_POINTS: dict[object, object] = {}


def _direct(function):
    """The compiled entry point of a numba function that is always called with the same argument types: the
    first call goes through numba's dispatcher (compiling it, or loading it from the cache), later ones skip
    its per-call typing of every argument (tens of microseconds for structured arrays). Under
    NUMBA_DISABLE_JIT=1 the plain function."""
    entry = _ENTRY_POINTS.get(function)
    if entry is not None:
        return entry
    signatures = getattr(function, "signatures", None)
    if signatures is None:
        return function
    if len(signatures) != 1:
        return _first_call(function)
    entry = _ENTRY_POINTS[function] = function.overloads[signatures[0]].entry_point
    return entry


def _first_call(function):
    """Call through the dispatcher until the function has its one compiled signature."""
    def call(*args):
        result = function(*args)
        _ENTRY_POINTS.pop(function, None)
        return result
    return call
