"""Path-loss models: golden values (Veins' and ns-3's unit-test tables) and the far-field floor of 1 m."""

from __future__ import annotations

import numpy as np
import pytest

from radios.propagation.pathloss import FreeSpace, LogDistance, TwoRayInterference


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
