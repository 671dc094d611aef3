"""Propagation models: golden values (Veins' and ns-3's unit-test tables) and statistical properties."""

from __future__ import annotations

import numpy as np
import pytest

from radios.ieee80211p.propagation import (
    Chain,
    FreeSpace,
    LogDistance,
    LogNormalShadowing,
    NakagamiFading,
    TwoRayInterference,
)


@pytest.mark.parametrize(("model", "distance_m", "gain"), [
    # Veins SimplePathlossModel tests: 5.9 GHz, 1 W sent, received power in W
    (FreeSpace(5.9e9, 2.0), 10.0, 1.634e-7),
    (FreeSpace(5.9e9, 2.0), 100.0, 1.634e-9),
    (FreeSpace(5.9e9, 2.2), 10.0, 1.0316e-7),
])
def test_free_space_golden(model: FreeSpace, distance_m: float, gain: float) -> None:
    assert model.gain(np.array([distance_m])) == pytest.approx(gain, rel=1e-3)


@pytest.mark.parametrize(("distance_m", "gain"), [
    # Veins TwoRayInterferenceModel test: 2.4 GHz, both antennas at 2 m, epsilon_r = 1.02
    (10.0, 9.5587819943e-7),
    (100.0, 2.0317806459e-8),
])
def test_two_ray_interference_golden(distance_m: float, gain: float) -> None:
    model = TwoRayInterference(2.4e9, 2.0, 2.0, 1.02)
    assert model.gain(np.array([distance_m])) == pytest.approx(gain, rel=1e-9)


def test_log_distance_is_reference_loss_then_10n_db_per_decade() -> None:
    model = LogDistance(exponent=2.0, ref_loss_db=47.86)
    loss_db = -10 * np.log10(model.gain(np.array([1.0, 10.0, 100.0, 1000.0])))
    assert loss_db == pytest.approx([47.86, 67.86, 87.86, 107.86], abs=1e-9)
    assert -10 * np.log10(LogDistance(3.0, 40.0).gain(np.array([100.0]))) == pytest.approx(100.0)


def test_log_distance_default_reference_is_friis_at_1_m_and_5_89_ghz() -> None:
    friis = FreeSpace(5.89e9).gain(np.array([1.0]))
    assert -10 * np.log10(friis) == pytest.approx(47.86, abs=0.01)


def test_distances_below_one_metre_count_as_one_metre() -> None:
    for model in (FreeSpace(5.89e9), LogDistance(2.0, 47.86), TwoRayInterference(5.89e9, 1.895, 1.895, 1.02)):
        assert model.gain(np.array([0.0, 0.5])) == pytest.approx(model.gain(np.array([1.0, 1.0])))


@pytest.mark.parametrize("m", [0.75, 1.0, 3.0])
def test_nakagami_is_mean_preserving_gamma(m: float) -> None:
    rng = np.random.default_rng(7)
    draws = NakagamiFading(m).gain(np.full(200_000, 500.0), rng)
    assert draws.mean() == pytest.approx(1.0, rel=0.01)
    assert draws.var() == pytest.approx(1.0 / m, rel=0.03)  # Gamma(m, 1/m): variance 1/m


def test_nakagami_by_distance_uses_1_5_near_and_0_75_far() -> None:
    rng = np.random.default_rng(3)
    near = NakagamiFading(m_by_distance=True).gain(np.full(200_000, 50.0), rng)
    far = NakagamiFading(m_by_distance=True).gain(np.full(200_000, 150.0), rng)
    assert near.var() == pytest.approx(1 / 1.5, rel=0.03)
    assert far.var() == pytest.approx(1 / 0.75, rel=0.03)


def test_log_normal_shadowing_is_zero_mean_in_db() -> None:
    db = 10 * np.log10(LogNormalShadowing(6.0).gain(np.ones(200_000), np.random.default_rng(5)))
    assert db.mean() == pytest.approx(0.0, abs=0.05)
    assert db.std() == pytest.approx(6.0, rel=0.01)


def test_chain_multiplies_and_never_exceeds_the_sent_power() -> None:
    chain = Chain([LogDistance(2.0, 0.0), NakagamiFading(1.0)])
    gains = chain.gain(np.full(10_000, 1.0), np.random.default_rng(1))
    assert gains.max() == 1.0  # 0 dB loss at 1 m: the fading would amplify, the cap holds
    median = Chain([LogDistance(2.0, 47.86), NakagamiFading(3.0)]).median_gain(np.array([100.0]))
    assert median == pytest.approx(LogDistance(2.0, 47.86).gain(np.array([100.0])))


def test_range_is_where_the_median_power_falls_below_the_threshold() -> None:
    chain = Chain([LogDistance(2.0, 47.86), NakagamiFading(3.0)])
    # 20 dBm - 47.86 dB - 20 log10(d) = -107 dBm  <=>  d = 10 ** (79.14 / 20) = 9057 m
    assert chain.range_m(20.0, -107.0, 1e6) == pytest.approx(10 ** (79.14 / 20), rel=2e-3)
    assert chain.range_m(20.0, -107.0, 5000.0) == pytest.approx(5000.0)
    assert chain.range_m(20.0, 30.0, 1e6) == 1.0
