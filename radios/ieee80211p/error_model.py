"""NIST OFDM error-rate model: the probability that a chunk of bits survives at a given SINR.

Miller, "Validation of 802.11a/UWB coexistence simulation", NIST (2003), as implemented by ns-3's
NistErrorRateModel and Veins' NistErrorRate: the uncoded bit error rate of the subcarrier modulation,
then the union bound on the decoded bit error rate of the K = 7 (133, 171) convolutional code and its
rate 2/3 and 3/4 puncturings under hard-decision Viterbi decoding, P_b <= 1/(2 k) * sum_d c_d D^d with
the Bhattacharyya parameter D = sqrt(4 p (1 - p)) and the distance-spectrum weights c_d the model uses;
a chunk of n bits survives with probability (1 - P_b)^n.

`chunk_success_rate` evaluates the model exactly for one value; `success_rate_db` evaluates it for arrays,
interpolating log(-log(1 - P_b)) on a 0.005 dB grid of the exact model (error below 1e-6 in the
success rate).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from radios.ieee80211p.constants import SIGNAL_BITS, SIGNAL_RATE_MBPS
from radios.ieee80211p.phy import mode

# Distance spectra (free distance first) of the rate 1/2 mother code and its 2/3 and 3/4 puncturings:
# code rate numerator k -> (d_free, (c_dfree, c_dfree+step, ...), step).
_SPECTRA: dict[int, tuple[int, tuple[int, ...], int]] = {
    1: (10, (36, 211, 1404, 11633, 77433, 502690, 3322763, 21292910, 134365911), 2),
    2: (6, (3, 70, 285, 1276, 6160, 27128, 117019, 498860, 2103891, 8784123), 1),
    3: (5, (42, 201, 1492, 10469, 62935, 379644, 2253373, 13073811, 75152755, 428005675), 1),
}
_GRID_LO_DB, _GRID_HI_DB, _GRID_STEP_DB = -10.0, 45.0, 0.005
_LOG_FLOOR, _LOG_CEILING = -690.0, 50.0  # bounds of log(-log(1 - P_b)): P_b ~ 1e-300 and P_b = 1


_ERFC = np.frompyfunc(math.erfc, 1, 1)  # the exact erfc, elementwise (numpy has none)


def _erfc(x: np.ndarray) -> np.ndarray:
    return np.asarray(_ERFC(x), dtype=float)


def uncoded_ber(modulation: str, sinr: float | np.ndarray) -> np.ndarray:
    """Bit error rate of the subcarrier modulation at linear SINRs (Gray-coded square QAM)."""
    sinr = np.asarray(sinr, float)
    if modulation == "BPSK":
        return 0.5 * _erfc(np.sqrt(sinr))
    if modulation == "QPSK":
        return 0.5 * _erfc(np.sqrt(sinr / 2.0))
    m = {"16-QAM": 16, "64-QAM": 64}[modulation]
    root = math.isqrt(m)
    return (root - 1) / (root * math.log2(root)) * _erfc(np.sqrt(sinr / (2.0 * (m - 1) / 3.0)))


def coded_ber(rate_mbps: float, sinr: float | np.ndarray) -> np.ndarray:
    """Decoded bit error rate bound of a 10 MHz data rate at linear SINRs, capped at 1."""
    m = mode(rate_mbps)
    p = uncoded_ber(m.modulation, sinr)
    numerator = m.code_rate[0]
    d_free, weights, step = _SPECTRA[numerator]
    bhattacharyya = np.sqrt(4.0 * p * (1.0 - p))
    total = sum(c * bhattacharyya ** (d_free + i * step) for i, c in enumerate(weights))
    return np.minimum(1.0, total / (2.0 * numerator))


def chunk_success_rate(rate_mbps: float, sinr: float, n_bits: int) -> float:
    """Probability that n_bits sent at rate_mbps all survive at a linear SINR."""
    return float((1.0 - coded_ber(rate_mbps, sinr)) ** n_bits)


@lru_cache(maxsize=16)
def _table(rate_mbps: float) -> tuple[np.ndarray, np.ndarray]:
    """SINR grid (dB) and log(-log(1 - P_b)) on it: the log of minus the log success rate per bit."""
    sinr_db = np.arange(_GRID_LO_DB, _GRID_HI_DB + _GRID_STEP_DB / 2, _GRID_STEP_DB)
    ber = coded_ber(rate_mbps, 10.0 ** (sinr_db / 10.0))
    with np.errstate(divide="ignore"):
        y = np.log(-np.log1p(-ber))
    return sinr_db, np.clip(y, _LOG_FLOOR, _LOG_CEILING)


def success_rate_db(rate_mbps: float, sinr_db: np.ndarray, n_bits: int) -> np.ndarray:
    """Vectorised chunk success rate for an array of SINRs in dB (same model, tabulated)."""
    grid_db, y = _table(rate_mbps)
    return np.exp(-n_bits * np.exp(np.interp(sinr_db, grid_db, y)))


@lru_cache(maxsize=16)
def _pair_table(rate_mbps: float) -> tuple[np.ndarray, np.ndarray]:
    """The grid in log10(SINR), the SIGNAL-field table as the real part and the data-rate table as the
    imaginary part, so that one interpolation serves both."""
    grid_db, signal = _table(SIGNAL_RATE_MBPS)
    return grid_db / 10.0, signal + 1j * _table(rate_mbps)[1]


def frame_success(rate_mbps: float, sinr: np.ndarray, n_bits: int) -> tuple[np.ndarray, np.ndarray]:
    """Success rates of a frame's two chunks at linear SINRs: the SIGNAL field (24 bits at BPSK 1/2) and
    the n_bits that follow at the data rate (same tables as `success_rate_db`)."""
    grid_lg, y = _pair_table(rate_mbps)
    both = np.interp(np.log10(sinr), grid_lg, y)
    return np.exp(-SIGNAL_BITS * np.exp(both.real)), np.exp(-n_bits * np.exp(both.imag))


def frame_draws_pass(rate_mbps: float, sinr: np.ndarray, n_bits: int | np.ndarray, gumbel_signal: np.ndarray,
                     gumbel_rest: np.ndarray) -> np.ndarray:
    """Whether both chunks of a frame survive their draw, the draws given as standard Gumbel variates g.
    A uniform draw u passes a success rate exp(-n e^y) iff u < exp(-n e^y); with g = -log(-log u) that is
    y + g < -log n, which needs no exponential (`frame_success` gives the rates themselves)."""
    grid_lg, y = _pair_table(rate_mbps)
    both = np.interp(np.log10(sinr), grid_lg, y)
    signal = both.real + gumbel_signal < -math.log(SIGNAL_BITS)
    return signal & (both.imag + gumbel_rest < -np.log(n_bits))


@lru_cache(maxsize=256)
def certain_db(rate_mbps: float, n_bits: int) -> float:
    """The SINR (dB) from which `success_rate_db` is exactly 1.0 in floating point (the tabulated rate is
    non-decreasing in the SINR), so callers may skip evaluating it there."""
    grid_db, y = _table(rate_mbps)
    below_one = np.flatnonzero(np.exp(-n_bits * np.exp(y)) < 1.0)
    return float(grid_db[below_one[-1] + 1]) if below_one.size < grid_db.size else float(grid_db[0])
