"""Frames that have ended at every in-range receiver, taken from the core's rings in one batch: their
receptions decided (`decider`), ready for the records and the deliveries."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from radios.ieee80211p.decider import Decider
from radios.ieee80211p.frames import Frame, Reason
from radios.ieee80211p.runner import CoreRunner
from radios.ieee80211p.state import LOCKED


class Finished(NamedTuple):
    """Per frame (in the order they ended): ring entry, number of in-range receivers; per (frame, receiver)
    row: the reception, its status and linear SINR (NaN where the receiver did not lock on it)."""

    tx: np.ndarray
    sizes: np.ndarray
    rx: np.ndarray
    status: np.ndarray
    sinr: np.ndarray


def take_finished(core: CoreRunner, decider: Decider, frames: dict[int, Frame], now_ns: int) -> Finished:
    """Decide and consume the frames that ended at their farthest receiver at or before now."""
    m = core.meta[0]
    ids = np.arange(m["oldest_tx"], m["next_tx"])
    ring = core.txs[ids % core.txs.size]
    done = (ring["finish_ns"] <= now_ns) & ~ring["consumed"]
    ids, tx = ids[done], ring[done]
    order = np.lexsort((ids, tx["finish_ns"]))
    ids, tx = ids[order], tx[order]
    core.txs["consumed"][ids % core.txs.size] = True
    _release(core)
    sizes = tx["receivers"]
    starts = np.cumsum(sizes) - sizes
    rows = np.repeat(tx["first_row"] - starts, sizes) + np.arange(int(sizes.sum()))
    rx = core.rx[rows % core.rx.size]
    status = rx["status"].copy()
    sinr = np.full(rows.size, np.nan)
    locked = (status == LOCKED).nonzero()[0]
    if locked.size:
        frame_of = np.repeat(np.arange(ids.size), sizes)[locked]
        payload = np.array([len(frames[f].payload) for f in tx["frame_id"].tolist()], np.int64)
        sinr[locked], ok = decider.decode(rx["power_mw"][locked], rx["interference_mw"][locked], frame_of, payload)
        status[locked] = np.where(ok, Reason.DECODED, Reason.SINR)
    return Finished(tx, sizes, rx, status, sinr)


def _release(core: CoreRunner) -> None:
    """Move the rings' oldest entries past the consumed transmissions."""
    m = core.meta[0]
    oldest = int(m["oldest_tx"])
    while oldest < m["next_tx"] and core.txs["consumed"][oldest % core.txs.size]:
        oldest += 1
    m["oldest_tx"] = oldest
    m["oldest_row"] = core.txs["first_row"][oldest % core.txs.size] if oldest < m["next_tx"] else m["next_row"]
