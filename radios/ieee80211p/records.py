"""Records of a run: every transmission, every (frame, in-range receiver) outcome and every drop.

Transmissions and drops are lists of tuples; receptions are kept per frame as the arrays the medium
already has, and compacted every few thousand frames into blocks of small dtypes (int32 ids, float32
distances and powers, int8 reasons). All come out as dicts of numpy columns, which
`pandas.DataFrame(...)` takes as they are. Times are exact integer nanoseconds. Whether rows are kept or
not, running totals are: frames on air and their bytes, each frame's MAC access delay (enqueue to
transmission start, `radios.durations.DurationSummary`), drops by reason and reception outcomes by
reason, so that a long run needs memory for none of its rows.
"""

from __future__ import annotations

from array import array

import numpy as np

from radios.durations import DurationSummary
from radios.ieee80211p.frames import Frame, Reason

TX_COLUMNS = ("frame_id", "sender", "ac", "payload_bytes", "enqueue_ns", "tx_start_ns", "airtime_ns")
DROP_COLUMNS = ("frame_id", "sender", "ac", "enqueue_ns", "time_ns", "reason")
RX_COLUMNS = ("frame_id", "receiver", "distance_m", "rx_power_dbm", "sinr_db", "tx_start_ns", "rx_start_ns",
              "rx_end_ns", "reason")
RECEPTION_REASONS = (Reason.DECODED, Reason.BELOW_SENSITIVITY, Reason.RECEIVER_BUSY, Reason.TRANSMITTING,
                     Reason.SINR, Reason.NODE_REMOVED)
_COMPACT_EVERY = 4096  # frames


class Records:
    """Append-only run records and running totals; `keep_receptions=False` keeps no rows, only the totals."""

    def __init__(self, keep_receptions: bool = True) -> None:
        self.keep_receptions = keep_receptions
        self._tx: list[tuple[int, ...]] = []
        self._drops: list[tuple[int, ...]] = []
        self._pending: list[tuple] = []  # per frame, not compacted yet
        self._blocks: list[dict[str, np.ndarray]] = []
        self._outcomes = np.zeros(max(Reason) + 1, np.int64)
        self.frames_on_air = 0
        self.bytes_on_air = 0
        self._access_delay = DurationSummary()
        self._delays_waiting = array("q")  # access delays not yet summarised
        self._drop_counts = np.zeros(max(Reason) + 1, np.int64)

    def transmission(self, frame: Frame, airtime_ns: int) -> None:
        self.frames_on_air += 1
        self.bytes_on_air += len(frame.payload)
        self._delays_waiting.append(frame.tx_start_ns - frame.enqueue_ns)
        if len(self._delays_waiting) >= _COMPACT_EVERY:
            self._summarise_delays()
        if self.keep_receptions:
            self._tx.append((frame.frame_id, frame.sender, frame.ac, len(frame.payload), frame.enqueue_ns,
                             frame.tx_start_ns, airtime_ns))

    def drop(self, frame: Frame, reason: Reason, time_ns: int) -> None:
        self._drop_counts[reason] += 1
        if self.keep_receptions:
            self._drops.append((frame.frame_id, frame.sender, frame.ac, frame.enqueue_ns, time_ns, reason))

    def _summarise_delays(self) -> None:
        self._access_delay.add(np.frombuffer(self._delays_waiting, np.int64))
        self._delays_waiting = array("q")

    def access_delay(self) -> DurationSummary:
        """The MAC access delay (enqueue to transmission start) of every frame put on air."""
        if self._delays_waiting:
            self._summarise_delays()
        return self._access_delay

    def drop_counts(self) -> dict[str, int]:
        """Frames that never went on air, by `Reason` name, most frequent first (ties by reason)."""
        order = np.argsort(-self._drop_counts, kind="stable")
        return {Reason(int(r)).name: int(self._drop_counts[r]) for r in order if self._drop_counts[r]}

    def receptions_of(self, frame: Frame, airtime_ns: int, receivers: np.ndarray, distance_m: np.ndarray,
                      power_mw: np.ndarray, delay_ns: np.ndarray, reason: np.ndarray, locked: np.ndarray,
                      sinr: np.ndarray) -> None:
        """The outcome of one frame at each in-range receiver (node ids); `sinr` is over `locked`, the
        indices of the receivers that locked on it. The arrays must not change afterwards."""
        self._pending.append((frame.frame_id, frame.tx_start_ns, airtime_ns, receivers, distance_m, power_mw,
                              delay_ns, reason, locked, sinr))
        if len(self._pending) >= _COMPACT_EVERY:
            self._compact()

    def receptions_batch(self, frame_ids: np.ndarray, tx_start_ns: np.ndarray, airtime_ns: np.ndarray,
                         sizes: np.ndarray, receivers: np.ndarray, distance_m: np.ndarray, power_mw: np.ndarray,
                         delay_ns: np.ndarray, reason: np.ndarray, sinr: np.ndarray) -> None:
        """The outcomes of many frames at once: per frame its id, start, airtime and number of in-range
        receivers (`sizes`), then per (frame, receiver) row the columns of `receptions_of`, `sinr` being NaN
        where the receiver did not lock on the frame."""
        self._compact()
        reason = reason.astype(np.int8)
        if not self.keep_receptions:
            self._outcomes += np.bincount(reason, minlength=self._outcomes.size)
            return
        self._blocks.append({
            "frames": np.array((frame_ids, tx_start_ns, airtime_ns, sizes), np.int64).reshape(4, -1),
            "receiver": receivers.astype(np.int32), "distance_m": distance_m.astype(np.float32),
            "rx_power_mw": power_mw.astype(np.float32), "sinr": sinr.astype(np.float32),
            "delay_ns": delay_ns.astype(np.int32), "reason": reason,
        })

    def _compact(self) -> None:
        if not self._pending:
            return
        ids, starts, airtimes, receivers, distance, power, delay, reason, locked, sinr = zip(
            *self._pending, strict=True)
        self._pending = []
        reason_col = np.concatenate(reason, dtype=np.int8)
        if not self.keep_receptions:
            self._outcomes += np.bincount(reason_col, minlength=self._outcomes.size)
            return
        sizes = np.array([r.size for r in receivers])
        offsets = np.cumsum(sizes) - sizes
        sinr_col = np.full(int(sizes.sum()), np.nan, np.float32)
        where = np.concatenate([o + lk for o, lk in zip(offsets.tolist(), locked, strict=True)])
        sinr_col[where] = np.concatenate(sinr)
        self._blocks.append({
            "frames": np.array((ids, starts, airtimes, sizes), np.int64),
            "receiver": np.concatenate(receivers, dtype=np.int32),
            "distance_m": np.concatenate(distance, dtype=np.float32),
            "rx_power_mw": np.concatenate(power, dtype=np.float32),
            "sinr": sinr_col,
            "delay_ns": np.concatenate(delay, dtype=np.int32),
            "reason": reason_col,
        })

    def transmissions(self) -> dict[str, np.ndarray]:
        """One row per frame put on air (none kept without `keep_receptions`)."""
        return _columns(TX_COLUMNS, self._tx)

    def drops(self) -> dict[str, np.ndarray]:
        """One row per frame that never went on air (QUEUE_FULL, REPLACED, NODE_REMOVED; none kept without
        `keep_receptions`)."""
        return _columns(DROP_COLUMNS, self._drops)

    def receptions(self) -> dict[str, np.ndarray]:
        """One row per (frame, receiver within the interference range): distance, received power, SINR
        (NaN unless the receiver locked on it), exact arrival and end times, and `Reason` code."""
        self._compact()
        if not self._blocks:
            return {c: np.empty(0) for c in RX_COLUMNS}
        col = {name: np.concatenate([b[name] for b in self._blocks], axis=-1) for name in self._blocks[0]}
        ids, starts, airtimes, sizes = col.pop("frames")
        frame_id, tx_start, airtime = (np.repeat(c, sizes) for c in (ids, starts, airtimes))
        rx_start = tx_start + col["delay_ns"]
        with np.errstate(divide="ignore"):
            power_dbm = 10.0 * np.log10(col["rx_power_mw"].astype(np.float64))
            sinr_db = 10.0 * np.log10(col["sinr"].astype(np.float64))
        return {"frame_id": frame_id, "receiver": col["receiver"].astype(np.int64),
                "distance_m": col["distance_m"], "rx_power_dbm": power_dbm, "sinr_db": sinr_db,
                "tx_start_ns": tx_start, "rx_start_ns": rx_start, "rx_end_ns": rx_start + airtime,
                "reason": col["reason"]}

    def outcome_counts(self) -> dict[str, int]:
        """How many (frame, in-range receiver) pairs ended with each reception outcome."""
        self._compact()
        counts = self._outcomes.copy()
        for block in self._blocks:
            counts += np.bincount(block["reason"], minlength=counts.size)
        return {r.name: int(counts[r]) for r in RECEPTION_REASONS}


def _columns(names: tuple[str, ...], rows: list[tuple[int, ...]]) -> dict[str, np.ndarray]:
    table = np.array(rows, np.int64).reshape(-1, len(names))
    return {name: table[:, i] for i, name in enumerate(names)}
