"""The headway reward of Eq. (1): 0 below the safe time headway t_min, growing above it.

Eq. (1) reads r = 0 if t_headway <= t_min, else max((t_headway - t_min) / t_min, 1). Taken literally
the max makes the reward unbounded (and at least 1 as soon as the headway is safe); we read it as a
cap, min(..., 1), and keep the printed form selectable as ``"paper_max"``.

No leader is a headway of +inf. Both forms give it the value 1: the capped form's limit, and for
``"paper_max"`` the same cap, because an infinite reward would poison every average it enters
(Algorithm 2 averages rewards over neighbours). NaN headways are rejected: they mean a bug upstream.

A collision is not a headway: the caller overwrites the collided vehicles' reward with its
``collision_reward`` (default -1, 0 reproduces the paper), e.g.
``np.where(collided, collision_reward, headway_reward(h))``.

Eq. (1) alone makes standing still as good as driving freely (an infinite headway either way): once a
safety layer prevents crashes, a fleet that learns from it stands still. ``"flow_merge"`` is the reward of
the paper's toolchain for this very merge (Flow's MergePOEnv; Wu et al., "Flow", IEEE T-RO 2022), per
vehicle: a desired-velocity term plus 0.1 times the headway penalty min((h - t_min) / t_min, 0), floored
at 0. (Eq. (1) as printed reads like that penalty with its min and max swapped.)
"""

from __future__ import annotations

import numpy as np

from radios.config import check_choice, check_positive

REWARD_FORMS = ("capped", "paper_max", "flow_merge")
T_MIN_S = 2.0
NO_LEADER_REWARD = 1.0


def headway_reward(headway_s: np.ndarray, t_min_s: float = T_MIN_S, form: str = "capped") -> np.ndarray:
    """Eq. (1) for every vehicle at once; +inf (no leader) gives 1 in both forms."""
    check_positive("t_min_s", t_min_s)
    check_choice("reward_form", form, REWARD_FORMS)
    h = np.asarray(headway_s, dtype=np.float64)
    if np.isnan(h).any():
        raise ValueError("headway_s contains NaN: use +inf for 'no leader'")
    excess = (h - t_min_s) / t_min_s
    shaped = np.minimum(excess, 1.0) if form == "capped" else np.maximum(excess, 1.0)
    shaped = np.where(np.isposinf(h), NO_LEADER_REWARD, shaped)
    return np.where(h <= t_min_s, 0.0, shaped)


#: Flow's MergePOEnv weights of its velocity and headway terms (eta1, eta2).
FLOW_VELOCITY_WEIGHT, FLOW_HEADWAY_WEIGHT = 1.0, 0.1


def flow_merge_reward(headway_s: np.ndarray, speed_m_s: np.ndarray, desired_speed_m_s: float,
                      t_min_s: float = T_MIN_S) -> np.ndarray:
    """Flow's merge reward per vehicle: max(v_des - |v - v_des|, 0) / v_des + 0.1 min((h - t_min) / t_min, 0),
    floored at 0; no leader, or standing still (headway +inf), costs no headway penalty."""
    check_positive("desired_speed_m_s", desired_speed_m_s)
    check_positive("t_min_s", t_min_s)
    v = np.asarray(speed_m_s, dtype=np.float64)
    velocity = np.maximum(desired_speed_m_s - np.abs(v - desired_speed_m_s), 0.0) / desired_speed_m_s
    h = np.asarray(headway_s, dtype=np.float64)
    if np.isnan(h).any():
        raise ValueError("headway_s contains NaN: use +inf for 'no leader'")
    penalty = np.where(np.isposinf(h), 0.0, np.minimum((h - t_min_s) / t_min_s, 0.0))
    return np.maximum(FLOW_VELOCITY_WEIGHT * velocity + FLOW_HEADWAY_WEIGHT * penalty, 0.0)


def step_reward(form: str, headway_s: np.ndarray, speed_m_s: np.ndarray, *, t_min_s: float,
                desired_speed_m_s: float) -> np.ndarray:
    """Every learner's reward of one update in the chosen form (`desired_speed_m_s` for `flow_merge` only)."""
    if form == "flow_merge":
        return flow_merge_reward(headway_s, speed_m_s, desired_speed_m_s, t_min_s)
    return headway_reward(headway_s, t_min_s, form)
