"""OFDM PHY timing at 10 MHz: the data-rate modes, frame airtime and the thermal noise floor."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

from radios.ieee80211p import constants as k


@dataclass(frozen=True)
class OfdmMode:
    """One row of Table 17-4: modulation, coded bits per subcarrier, code rate and data bits per symbol."""

    rate_mbps: float
    modulation: str
    bits_per_subcarrier: int
    code_rate: tuple[int, int]
    data_bits_per_symbol: int


def mode(rate_mbps: float) -> OfdmMode:
    """The OFDM mode of a 10 MHz data rate (3, 4.5, 6, 9, 12, 18, 24 or 27 Mbit/s)."""
    modulation, n_bpsc, code_rate, n_dbps = k.OFDM_RATES[rate_mbps]
    return OfdmMode(rate_mbps, modulation, n_bpsc, code_rate, n_dbps)


def mpdu_bytes(payload_bytes: int) -> int:
    """MPDU length L: payload plus MAC header, LLC/SNAP and FCS."""
    return payload_bytes + k.MPDU_OVERHEAD_BYTES


def psdu_bits(payload_bytes: int) -> int:
    """Bits sent after the SIGNAL field: SERVICE + 8 L + tail (17.3.5)."""
    return k.SERVICE_BITS + 8 * mpdu_bytes(payload_bytes) + k.TAIL_BITS


@lru_cache(maxsize=4096)
def airtime_ns(payload_bytes: int, rate_mbps: float) -> int:
    """Frame airtime (17.4.3): T_PREAMBLE + T_SIGNAL + T_SYM * ceil((16 + 8 L + 6) / N_DBPS)."""
    n_symbols = math.ceil(psdu_bits(payload_bytes) / mode(rate_mbps).data_bits_per_symbol)
    return k.PREAMBLE_NS + k.SIGNAL_NS + k.SYMBOL_NS * n_symbols


def noise_floor_dbm(noise_figure_db: float, bandwidth_hz: float = k.BANDWIDTH_HZ) -> float:
    """Thermal noise power in the channel: -174 dBm/Hz + 10 log10(B) + noise figure."""
    return k.THERMAL_NOISE_DBM_PER_HZ + 10.0 * math.log10(bandwidth_hz) + noise_figure_db
