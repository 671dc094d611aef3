"""PHY timing: airtime equals the 17.4.3 TXTIME formula exactly; the noise floor."""

from __future__ import annotations

import math

import pytest

from radios.ieee80211p import constants as k
from radios.ieee80211p.phy import airtime_ns, mode, mpdu_bytes, noise_floor_dbm, psdu_bits

N_DBPS = {3.0: 24, 4.5: 36, 6.0: 48, 9.0: 72, 12.0: 96, 18.0: 144, 24.0: 192, 27.0: 216}


@pytest.mark.parametrize("rate", sorted(N_DBPS))
@pytest.mark.parametrize("payload", [0, 1, 50, 100, 200, 300, 1000, 1500, 2296])
def test_airtime_is_the_txtime_formula(rate: float, payload: int) -> None:
    length = payload + 24 + 8 + 4
    symbols = math.ceil((16 + 8 * length + 6) / N_DBPS[rate])
    assert airtime_ns(payload, rate) == (32 + 8 + 8 * symbols) * 1000


def test_200_byte_payload_at_6_mbps_takes_360_us() -> None:
    assert airtime_ns(200, 6.0) == 360_000


def test_table_17_4_rows() -> None:
    assert [mode(r).data_bits_per_symbol for r in sorted(N_DBPS)] == [N_DBPS[r] for r in sorted(N_DBPS)]
    assert mode(27.0).modulation == "64-QAM" and mode(27.0).code_rate == (3, 4)
    assert mode(4.5).modulation == "BPSK" and mode(4.5).code_rate == (3, 4)


def test_mpdu_and_psdu_sizes() -> None:
    assert mpdu_bytes(200) == 236
    assert psdu_bits(200) == 16 + 8 * 236 + 6


def test_noise_floor_at_10_mhz_with_7_db_noise_figure() -> None:
    assert noise_floor_dbm(7.0) == pytest.approx(-97.0, abs=1e-9)


def test_slot_sifs_and_edca_parameters() -> None:
    assert (k.SLOT_NS, k.SIFS_NS) == (13_000, 32_000)
    assert k.EDCA_PARAMETERS == ((9, 15, 1023), (6, 15, 1023), (3, 7, 15), (2, 3, 7))
