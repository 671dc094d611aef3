"""Transport-block sizing: how many bits a resource block carries and how many RBs a buffer needs.

A PUSCH/PDSCH RB pair carries `UL_DATA_RES_PER_RB`/`DL_DATA_RES_PER_RB` data resource elements
(TS 36.211, see `constants`); at a CQI's efficiency (TS 36.213 Table 7.2.3-1) that is
floor(REs x efficiency) bits per RB, less one 24-bit CRC per transport block (TS 36.212 §5.1.1).
This replaces the TBS tables of TS 36.213 §7.1.7 by the efficiency they were designed around.
"""

from __future__ import annotations

import math

import numpy as np

from radios.lte import constants as c

UPLINK = 0
DOWNLINK = 1
_DATA_RES = (c.UL_DATA_RES_PER_RB, c.DL_DATA_RES_PER_RB)
_CRC_BITS = c.TB_CRC_BITS


def bits_per_rb(direction: int, cqi: int) -> int:
    """Data bits one RB pair carries in `direction` (UPLINK/DOWNLINK) at CQI `cqi`."""
    return math.floor(_DATA_RES[direction] * c.CQI_EFFICIENCY[cqi])


def rbs_needed(payload_bytes: int, bits_per_rb_: int) -> int:
    """RBs of one transport block that carry `payload_bytes` plus the TB CRC."""
    return -(-(payload_bytes * 8 + _CRC_BITS) // bits_per_rb_)


def tb_payload_bytes(n_rb: int, bits_per_rb_: int) -> int:
    """Payload bytes a transport block of `n_rb` RBs carries (0 if the CRC does not fit)."""
    bits = n_rb * bits_per_rb_ - _CRC_BITS
    return bits // 8 if bits > 0 else 0


class CqiByDistance:
    """A distance-band CQI table: the CQI of the first band whose max distance covers the UE."""

    def __init__(self, direction: int, fixed_cqi: int, bands: tuple[tuple[float, int], ...]) -> None:
        self._fixed = bits_per_rb(direction, fixed_cqi)
        self._edges_m = np.array([b[0] for b in bands], dtype=float)
        self._bits = np.array([bits_per_rb(direction, b[1]) for b in bands], dtype=np.int64)

    def bits_per_rb(self, distance_m: np.ndarray) -> np.ndarray:
        """Bits per RB for each distance (the fixed CQI's when there is no table)."""
        if not self._edges_m.size:
            return np.full(distance_m.shape, self._fixed, dtype=np.int64)
        band = np.minimum(np.searchsorted(self._edges_m, distance_m, side="left"), self._bits.size - 1)
        return self._bits[band]
