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
"""

from __future__ import annotations

import numpy as np

from radios.config import check_choice, check_positive

REWARD_FORMS = ("capped", "paper_max")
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
