"""The channel core's state: per-node scalars, EDCA counters and queues, its event heap, and rings of the
frames on air and their receptions, as numpy structured arrays the sequential core (`core`) works on.

Per station (a node on the medium, by its index): its own transmission, its lock on a frame (with the
interference it saw so far), the received energy, the busy/idle state of carrier sense (17.3.10.6) and
the busy time. Per station and access category: an EDCA counter (10.22.2) and a bounded FIFO queue of
frame ids. Transmissions and receptions are rings indexed by ever-growing ids (id modulo capacity), so
the heap can refer to them while the medium consumes the finished ones.
"""

from __future__ import annotations

import numpy as np

from radios.ieee80211p import constants as k

FOREVER_NS = np.iinfo(np.int64).max // 4  # "not counting", "nothing pending"
NEVER_NS = -FOREVER_NS  # "before anything"

# Reception statuses besides the `Reason` codes: not arrived yet, locked on (tentative until the frame ends).
PENDING = 0
LOCKED = 9

# Heap event kinds, in their order at equal times: signals end (intervals are half-open), counters reach 0
# (a signal arriving exactly at a slot boundary does not stop a transmission there), signals arrive.
END, TX_END, DUE, ARRIVE = 0, 1, 2, 3
EVENT_KINDS = 4  # an event is stored as ref * EVENT_KINDS + kind
PRIORITY = (0, 0, 1, 2)
PRIORITY_SHIFT = 56  # heap order key: priority above the sequence number (a row id, or station * 4 + ac)

STATION = np.dtype([
    ("alive", np.bool_), ("tx_end_ns", np.int64),
    ("lock_row", np.int64), ("lock_power_mw", np.float64), ("preamble_end_ns", np.int64),
    ("max_interference_mw", np.float64), ("interference_due", np.bool_),  # not yet taken at the preamble end
    ("energy_mw", np.float64), ("signals", np.int64),
    ("busy", np.bool_), ("busy_since_ns", np.int64), ("idle_since_ns", np.int64), ("past_busy_ns", np.int64),
], align=True)
COUNTER = np.dtype([
    ("aifs_ns", np.int64), ("cw", np.int64), ("cw_min", np.int64), ("cw_max", np.int64),
    ("counting", np.bool_), ("slots_left", np.int64), ("gap_start_ns", np.int64), ("due_ns", np.int64),
    ("head", np.int64), ("queued", np.int64),
], align=True)
QUEUED = np.dtype([("frame_id", np.int64), ("airtime_ns", np.int64)], align=True)
EVENT = np.dtype([("time_ns", np.int64), ("order", np.int64), ("event", np.int64)], align=True)
TRANSMISSION = np.dtype([("frame_id", np.int64), ("sender", np.int64), ("start_ns", np.int64),
                         ("airtime_ns", np.int64), ("finish_ns", np.int64), ("first_row", np.int64),
                         ("receivers", np.int64), ("consumed", np.bool_)], align=True)
RECEPTION = np.dtype([("tx_id", np.int64), ("station", np.int64), ("distance_m", np.float64), ("power_mw", np.float64),
                      ("delay_ns", np.int64), ("status", np.int64), ("interference_mw", np.float64)], align=True)
NEAR = np.dtype([("station", np.int64), ("distance_m", np.float64), ("delay_ns", np.int64),
                 ("median_mw", np.float64), ("group", np.int64)], align=True)
#: counts (`queued`: the frames in every queue) and cursors; `fixed_backoffs`: the backoff draws are slot
#: counts, not uniforms (tests)
META = np.dtype([("heap_size", np.int64), ("queued", np.int64), ("next_tx", np.int64), ("next_row", np.int64),
                 ("oldest_tx", np.int64), ("oldest_row", np.int64), ("backoff_used", np.int64),
                 ("backoff_size", np.int64), ("fixed_backoffs", np.bool_), ("fading_size", np.int64),
                 ("now_ns", np.int64), ("latest_finish_ns", np.int64), ("tx_mw", np.float64),
                 ("sensitivity_mw", np.float64), ("cca_threshold_mw", np.float64)], align=True)


def stations(n: int) -> np.ndarray:
    """n stations, none alive."""
    s = np.zeros(n, STATION)
    s["lock_row"] = -1
    s["tx_end_ns"] = s["idle_since_ns"] = NEVER_NS
    return s


def counters(n: int) -> np.ndarray:
    """(n, 4) EDCA counters with the dot11OCBActivated parameters of each access category (Table 9-137)."""
    c = np.zeros((n, len(k.EDCA_PARAMETERS)), COUNTER)
    for ac, (aifsn, cw_min, cw_max) in enumerate(k.EDCA_PARAMETERS):
        c["aifs_ns"][:, ac] = k.SIFS_NS + aifsn * k.SLOT_NS
        c["cw"][:, ac] = c["cw_min"][:, ac] = cw_min
        c["cw_max"][:, ac] = cw_max
    c["due_ns"] = FOREVER_NS
    return c


def grown(array: np.ndarray, n: int, fresh: np.ndarray) -> np.ndarray:
    """The array with its first axis grown to n, the new entries taken from `fresh` (of length >= n)."""
    out = fresh[:n].copy()
    out[:array.shape[0]] = array
    return out


def regrown_ring(ring: np.ndarray, first_id: int, end_id: int, size: int) -> np.ndarray:
    """A ring of `size` entries holding the ids [first_id, end_id) of `ring` at their new places."""
    out = np.zeros(size, ring.dtype)
    ids = np.arange(first_id, end_id)
    out[ids % size] = ring[ids % ring.size]
    return out
