"""IEEE 802.11p constants: the OFDM PHY at 10 MHz channel spacing, outside the context of a BSS.

Every value cites IEEE Std 802.11-2016 (clause or table); defaults that are not in the standard
(receiver sensitivity, noise figure, antenna height, queue length) say where they come from.
Times are integer nanoseconds.
"""

from __future__ import annotations

from radios.units import NS_PER_US

# --- OFDM PHY timing, 10 MHz (Table 17-5 "Timing-related parameters"; 17.4.3 "TXTIME calculation") ---
PREAMBLE_NS = 32 * NS_PER_US  # T_PREAMBLE: short + long training sequences
SIGNAL_NS = 8 * NS_PER_US  # T_SIGNAL: the SIGNAL field, one OFDM symbol at BPSK 1/2
SYMBOL_NS = 8 * NS_PER_US  # T_SYM
SERVICE_BITS = 16  # 17.3.5.2 SERVICE field, prepended to the PSDU
TAIL_BITS = 6  # 17.3.5.3 PPDU tail bits
SIGNAL_BITS = 24  # 17.3.4 SIGNAL field: RATE 4 + reserved 1 + LENGTH 12 + parity 1 + tail 6

# --- OFDM PHY characteristics, 10 MHz (Table 17-21) ---
SLOT_NS = 13 * NS_PER_US  # aSlotTime
SIFS_NS = 32 * NS_PER_US  # aSIFSTime
CW_MIN = 15  # aCWmin
CW_MAX = 1023  # aCWmax
BANDWIDTH_HZ = 10e6  # 10 MHz channel spacing (17.1.1)
CCA_THRESHOLD_DBM = -65.0  # 17.3.10.6 CCA sensitivity at 10 MHz: energy detect threshold

# --- MPDU overhead added to the payload: L = payload + 36 octets (MAC header, LLC/SNAP and FCS below) ---
MAC_HEADER_BYTES = 24  # 9.3.2.1 data frame header without QoS Control / HT Control
LLC_SNAP_BYTES = 8  # IEEE 802.2 LLC + SNAP header (RFC 1042 encapsulation)
FCS_BYTES = 4  # 9.2.4.8 FCS field
MPDU_OVERHEAD_BYTES = MAC_HEADER_BYTES + LLC_SNAP_BYTES + FCS_BYTES
MAX_PAYLOAD_BYTES = 2304 - LLC_SNAP_BYTES  # 9.2.4.7: the MSDU (LLC/SNAP + payload) is at most 2304 octets

# --- Data rates at 10 MHz (Table 17-4 "Modulation-dependent parameters") ---
# rate Mbit/s -> (modulation, coded bits per subcarrier N_BPSC, code rate as (num, den), N_DBPS)
OFDM_RATES: dict[float, tuple[str, int, tuple[int, int], int]] = {
    3.0: ("BPSK", 1, (1, 2), 24),
    4.5: ("BPSK", 1, (3, 4), 36),
    6.0: ("QPSK", 2, (1, 2), 48),
    9.0: ("QPSK", 2, (3, 4), 72),
    12.0: ("16-QAM", 4, (1, 2), 96),
    18.0: ("16-QAM", 4, (3, 4), 144),
    24.0: ("64-QAM", 6, (2, 3), 192),
    27.0: ("64-QAM", 6, (3, 4), 216),
}
SIGNAL_RATE_MBPS = 3.0  # 17.3.4.1: the SIGNAL field is sent at BPSK 1/2

# --- EDCA for dot11OCBActivated (Table 9-137 "Default EDCA Parameter Set element parameter values",
# column "dot11OCBActivated"), listed BK, BE, VI, VO: (AIFSN, CWmin, CWmax) ---
EDCA_PARAMETERS: tuple[tuple[int, int, int], ...] = (
    (9, CW_MIN, CW_MAX),  # AC_BK
    (6, CW_MIN, CW_MAX),  # AC_BE
    (3, (CW_MIN + 1) // 2 - 1, CW_MIN),  # AC_VI: 7 / 15
    (2, (CW_MIN + 1) // 4 - 1, (CW_MIN + 1) // 2 - 1),  # AC_VO: 3 / 7
)

# --- Defaults outside the standard ---
THERMAL_NOISE_DBM_PER_HZ = -174.0  # kT at 290 K
NOISE_FIGURE_DB = 7.0  # receiver noise figure, as in Veins' 802.11p examples
SENSITIVITY_DBM = -89.0  # Veins' default Decider80211p sensitivity (below the -85 dBm minimum of Table 17-18)
TX_POWER_DBM = 20.0
CARRIER_HZ = 5.89e9  # channel 178 (the ITS control channel)
ANTENNA_HEIGHT_M = 1.895  # roof-mounted antenna, as in Veins' examples
TWO_RAY_PERMITTIVITY = 1.02  # relative permittivity of the road, Sommer et al. (2012)
LOG_DISTANCE_REF_LOSS_DB = 47.86  # Friis loss at 1 m and 5.89 GHz, 20 log10(4 pi / lambda)
QUEUE_LENGTH = 16  # frames per access category
