"""NIST OFDM error-rate model: hand-checked values, monotonicity, limits, and the tabulated evaluation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from radios.ieee80211p import error_model as em
from radios.ieee80211p.constants import OFDM_RATES

RATES = sorted(OFDM_RATES)


def test_uncoded_ber_values() -> None:
    assert em.uncoded_ber("BPSK", 1.0) == pytest.approx(0.5 * math.erfc(1.0))
    assert em.uncoded_ber("QPSK", 2.0) == pytest.approx(0.5 * math.erfc(1.0))
    assert em.uncoded_ber("16-QAM", 10.0) == pytest.approx(0.375 * math.erfc(1.0))  # sqrt(snr / 10)
    assert em.uncoded_ber("64-QAM", 42.0) == pytest.approx(7 / 24 * math.erfc(1.0))  # sqrt(snr / 42)


def test_coded_ber_of_rate_one_half_is_the_union_bound() -> None:
    p = 0.5 * math.erfc(math.sqrt(10.0))  # BPSK at 10 dB
    d = math.sqrt(4 * p * (1 - p))
    weights = (36, 211, 1404, 11633, 77433, 502690, 3322763, 21292910, 134365911)
    expected = 0.5 * sum(c * d ** (10 + 2 * i) for i, c in enumerate(weights))
    assert em.coded_ber(3.0, 10.0) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("rate", RATES)
def test_success_rate_is_monotone_and_goes_from_0_to_1(rate: float) -> None:
    sinr_db = np.linspace(-10.0, 45.0, 2001)
    psr = em.success_rate_db(rate, sinr_db, 1910)
    assert np.all(np.diff(psr) >= 0.0)
    assert psr[0] < 1e-12  # well below threshold: certain loss
    assert psr[-1] == 1.0  # well above: certain success
    exact = [em.chunk_success_rate(rate, 10 ** (x / 10), 1910) for x in (-5.0, 40.0)]
    assert exact[0] < 1e-12 and exact[1] > 1 - 1e-12


@pytest.mark.parametrize("sinr_db", [5.0, 10.0, 20.0])
def test_bpsk_half_is_the_most_robust_and_64qam_three_quarters_the_least(sinr_db: float) -> None:
    psr = [em.chunk_success_rate(r, 10 ** (sinr_db / 10), 1910) for r in RATES]
    assert psr[0] == max(psr) and psr[-1] == min(psr)
    assert em.chunk_success_rate(3.0, 10.0, 1910) > 0.99 > 1e-6 > em.chunk_success_rate(27.0, 10.0, 1910)


@pytest.mark.parametrize("rate", RATES)
@pytest.mark.parametrize("n_bits", [24, 1910, 18_000])
def test_tabulated_rate_matches_the_exact_model(rate: float, n_bits: int) -> None:
    sinr_db = np.random.default_rng(int(rate * 10) + n_bits).uniform(-12.0, 47.0, 400)
    exact = np.array([em.chunk_success_rate(rate, 10 ** (x / 10), n_bits) for x in sinr_db])
    assert em.success_rate_db(rate, sinr_db, n_bits) == pytest.approx(exact, abs=1e-6)


@pytest.mark.parametrize("rate", RATES)
def test_certain_db_is_where_the_rate_becomes_exactly_one(rate: float) -> None:
    edge = em.certain_db(rate, 1910)
    above = np.linspace(edge, 45.0, 500)
    assert np.all(em.success_rate_db(rate, above, 1910) == 1.0)
    assert em.success_rate_db(rate, np.array([edge - 0.01]), 1910)[0] < 1.0


@pytest.mark.parametrize("rate", RATES)
def test_frame_success_is_the_signal_field_then_the_rest(rate: float) -> None:
    sinr_db = np.linspace(-5.0, 35.0, 300)
    signal, rest = em.frame_success(rate, 10 ** (sinr_db / 10), 1910)
    assert signal == pytest.approx(em.success_rate_db(3.0, sinr_db, 24), abs=1e-9)
    assert rest == pytest.approx(em.success_rate_db(rate, sinr_db, 1910), abs=1e-9)


@pytest.mark.parametrize("rate", RATES)
def test_gumbel_draws_pass_exactly_when_the_uniform_draws_would(rate: float) -> None:
    rng = np.random.default_rng(int(rate * 2))
    sinr = 10 ** (rng.uniform(0.0, 25.0, 5000) / 10)
    u_signal, u_rest = rng.random(5000), rng.random(5000)
    signal, rest = em.frame_success(rate, sinr, 1910)
    passes = em.frame_draws_pass(rate, sinr, 1910, -np.log(-np.log(u_signal)), -np.log(-np.log(u_rest)))
    uniform = (u_signal < signal) & (u_rest < rest)
    near_a_boundary = (np.abs(u_signal - signal) < 1e-9) | (np.abs(u_rest - rest) < 1e-9)
    assert np.array_equal(passes[~near_a_boundary], uniform[~near_a_boundary])
    assert 0 < uniform.sum() < uniform.size  # both outcomes occur
