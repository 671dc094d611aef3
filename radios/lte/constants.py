"""LTE constants, each citing the 3GPP clause it comes from (Release 8 numbering, unchanged since).

Frame structure and resource grid
- TS 36.211 §4.1: a subframe (the scheduling interval, TTI) lasts 1 ms.
- TS 36.211 §5.2.3 / §6.2.3: a resource block is 12 subcarriers x one slot; with the normal cyclic
  prefix a subframe has 2 x 7 = 14 SC-FDMA/OFDM symbols (Tables 5.2.3-1, 6.2.3-1).
- TS 36.211 §5.5.2.1.2: the PUSCH demodulation reference signal takes one symbol per slot (2 per
  subframe), so a PUSCH RB pair carries 12 x 12 = 144 data resource elements.
- TS 36.211 §6.7 / §6.10.1: the PDCCH region takes 1-3 symbols (we take 3, the usual 10 MHz CFI) and
  the cell-specific reference signals of 2 antenna ports 16 REs per RB pair, 4 of them inside the
  control region, so a PDSCH RB pair carries 168 - 36 - 12 = 120 data REs.
- TS 36.101 Table 5.6-1: resource blocks per channel bandwidth.
- TS 36.212 §5.1.1: each transport block carries a 24-bit CRC.

Link adaptation
- TS 36.213 Table 7.2.3-1: the 4-bit CQI table (modulation, code rate x 1024, efficiency in bits per
  resource element); we use the efficiency to size transport blocks (bits = REs x efficiency), a
  standard approximation of the TBS tables of TS 36.213 §7.1.7.

MAC/PHY timing
- TS 36.213 §10.1.5 and Table 10.1.5-1: scheduling-request periodicities 1, 2, 5, 10, 20, 40, 80 ms,
  with a per-UE subframe offset (sr-ConfigIndex).
- TS 36.213 §8.0: an uplink grant received in subframe n applies to PUSCH in subframe n + 4.
- TS 36.213 §8.3 / TS 36.321 §5.4.2: synchronous uplink HARQ, feedback in n + 4, retransmission in
  n + 8 (8 HARQ processes); the downlink is asynchronous but, with the same 8 processes and n + 4
  ACK/NACK (TS 36.213 §10.1), is retransmitted 8 ms later in the usual case.

Per-packet overhead (bytes): IPv4 20 (RFC 791) + UDP 8 (RFC 768) + PDCP 2 (12-bit SN, TS 36.323
§6.2.3) + RLC UM 2 (10-bit SN, TS 36.322 §6.2.2.3) + MAC subheader 3 (TS 36.321 §6.1.2) = 35.

PDCP discard timer values: TS 36.331 §6.3.2 (PDCP-Config, discardTimer), TS 36.323 §5.4.
"""

from __future__ import annotations

from radios.units import NS_PER_MS

TTI_NS = NS_PER_MS
SUBCARRIERS_PER_RB = 12
SYMBOLS_PER_SUBFRAME = 14
UL_DMRS_SYMBOLS_PER_SUBFRAME = 2
DL_CONTROL_SYMBOLS = 3
DL_CRS_RES_OUTSIDE_CONTROL = 12

UL_DATA_RES_PER_RB = SUBCARRIERS_PER_RB * (SYMBOLS_PER_SUBFRAME - UL_DMRS_SYMBOLS_PER_SUBFRAME)
DL_DATA_RES_PER_RB = (SUBCARRIERS_PER_RB * (SYMBOLS_PER_SUBFRAME - DL_CONTROL_SYMBOLS)
                      - DL_CRS_RES_OUTSIDE_CONTROL)

TB_CRC_BITS = 24

RBS_PER_BANDWIDTH_MHZ: dict[float, int] = {1.4: 6, 3.0: 15, 5.0: 25, 10.0: 50, 15.0: 75, 20.0: 100}

# CQI index -> efficiency in bits per resource element (TS 36.213 Table 7.2.3-1; index 0 = out of range).
CQI_EFFICIENCY: tuple[float, ...] = (
    0.0, 0.1523, 0.2344, 0.3770, 0.6016, 0.8770, 1.1758, 1.4766,
    1.9141, 2.4063, 2.7305, 3.3223, 3.9023, 4.5234, 5.1152, 5.5547,
)

SR_PERIODS_MS: tuple[int, ...] = (1, 2, 5, 10, 20, 40, 80)
GRANT_TO_PUSCH_TTIS = 4
HARQ_RTT_TTIS = 8

IP_UDP_OVERHEAD_BYTES = 20 + 8
L2_OVERHEAD_BYTES = 2 + 2 + 3
SDU_OVERHEAD_BYTES = IP_UDP_OVERHEAD_BYTES + L2_OVERHEAD_BYTES

PDCP_DISCARD_TIMERS_MS: tuple[int, ...] = (50, 100, 150, 300, 500, 750, 1500)
