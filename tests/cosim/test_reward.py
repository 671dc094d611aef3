"""Eq. (1) at hand-picked headways, both forms, and the 'no leader' convention."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.reward import flow_merge_reward, headway_reward, step_reward
from radios.config import ConfigError

HEADWAYS_S = np.array([1.0, 2.0, 3.0, 4.0, 6.0, np.inf])


def test_capped_form_at_golden_headways() -> None:
    # t_min = 2 s: (h - 2) / 2 capped at 1; 0 at or below t_min; no leader (inf) = 1.
    expected = np.array([0.0, 0.0, 0.5, 1.0, 1.0, 1.0])
    np.testing.assert_array_equal(headway_reward(HEADWAYS_S), expected)


def test_paper_max_form_at_golden_headways() -> None:
    # The printed max((h - 2) / 2, 1): 1 as soon as h > t_min, unbounded above; no leader = cap 1.
    expected = np.array([0.0, 0.0, 1.0, 1.0, 2.0, 1.0])
    np.testing.assert_array_equal(headway_reward(HEADWAYS_S, form="paper_max"), expected)


def test_reward_just_above_t_min_is_small_in_capped_form() -> None:
    r = headway_reward(np.array([2.0 + 1e-9, 2.2]))
    assert r[0] > 0.0
    assert r[1] == pytest.approx(0.1)


def test_other_t_min_scales_the_ramp() -> None:
    np.testing.assert_allclose(headway_reward(np.array([1.0, 1.5, 2.0]), t_min_s=1.0), [0.0, 0.5, 1.0])


def test_negative_headway_is_zero_reward() -> None:
    assert headway_reward(np.array([-0.5]))[0] == 0.0


def test_bad_form_and_t_min_raise_config_error() -> None:
    with pytest.raises(ConfigError) as err:
        headway_reward(HEADWAYS_S, form="max")
    assert err.value.field == "reward_form"
    with pytest.raises(ConfigError) as err:
        headway_reward(HEADWAYS_S, t_min_s=0.0)
    assert err.value.field == "t_min_s"


def test_nan_headway_rejected() -> None:
    with pytest.raises(ValueError, match="NaN"):
        headway_reward(np.array([3.0, np.nan]))


def test_flow_merge_reward_at_golden_points() -> None:
    """Flow's merge reward, v_des 20 m/s, t_min 2 s: the velocity term, less 0.1 x the headway shortfall."""
    speed = np.array([20.0, 10.0, 0.0, 20.0, 20.0, 30.0, 10.0])
    headway = np.array([np.inf, np.inf, np.inf, 1.0, 3.0, np.inf, 0.0])
    expected = np.array([1.0, 0.5, 0.0, 1.0 - 0.1 * 0.5, 1.0, 0.5, 0.5 - 0.1])
    np.testing.assert_allclose(flow_merge_reward(headway, speed, 20.0, 2.0), expected)
    assert flow_merge_reward(np.array([0.0]), np.array([0.5]), 20.0)[0] == 0.0  # floored at 0


def test_standing_still_is_the_best_under_eq1_and_the_worst_under_flow_merge() -> None:
    standing, driving = (np.array([np.inf]), np.array([0.0])), (np.array([2.5]), np.array([18.0]))
    assert step_reward("capped", *standing, t_min_s=2.0, desired_speed_m_s=20.0)[0] == 1.0
    assert step_reward("capped", *driving, t_min_s=2.0, desired_speed_m_s=20.0)[0] < 1.0
    assert step_reward("flow_merge", *standing, t_min_s=2.0, desired_speed_m_s=20.0)[0] == 0.0
    assert step_reward("flow_merge", *driving, t_min_s=2.0, desired_speed_m_s=20.0)[0] == pytest.approx(0.9)
