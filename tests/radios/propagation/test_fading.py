"""Fading and shadowing: their statistical properties (unit mean, variance 1/m, zero mean in dB)."""

from __future__ import annotations

import numpy as np
import pytest

from radios.propagation.fading import LogNormalShadowing, NakagamiFading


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
