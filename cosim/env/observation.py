"""What an agent observes at each decision (every t_u by default): the learner's continuous features and what it
received, as one row.

The learner's discrete state (`cosim.state`) bins the same features; the row keeps them continuous, with
the unbounded ones capped (a headway beyond HEADWAY_CAP_S, no leader and standing still all read the cap)
and flags where a value does not exist. `FEATURES` is the layout, in column order:

    headway_s            time headway to the radar leader (gap / own speed), capped at HEADWAY_CAP_S
    speed_m_s            own speed
    speed_diff_m_s       leader's speed minus own (0 without a leader)
    has_leader           1 if a leader is within the radar's lookahead
    merge_gap_s          |merge conflict gap| (cosim.merge_gap), capped at MERGE_GAP_CAP_S (also when unknown)
    merge_gap_known      1 if a fresh awareness message tells of an other-road vehicle
    before_merge         1 on the highway before the merge point or on the ramp
    on_highway_before    road section, one-hot (cosim.awareness.RoadCode)
    on_ramp
    after_merge
    fed_reward           Algorithm 2's federated reward of this update (own Eq. (1) reward averaged with the
    fed_learning_rate    fresh received ones), learning rate and discount factor
    fed_discount
    fresh_messages       learners whose fresh message (within the freshness window) this learner holds
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from cosim.application import FleetApplication, Update
from cosim.awareness import RoadCode

HEADWAY_CAP_S = 10.0
MERGE_GAP_CAP_S = 10.0
FEATURES = ("headway_s", "speed_m_s", "speed_diff_m_s", "has_leader", "merge_gap_s", "merge_gap_known",
            "before_merge", "on_highway_before", "on_ramp", "after_merge", "fed_reward", "fed_learning_rate",
            "fed_discount", "fresh_messages")
_ROADS = (RoadCode.HIGHWAY_BEFORE_MERGE, RoadCode.RAMP, RoadCode.AFTER_MERGE)


def observation_space(speed_cap_m_s: float, reward_high: float, max_learners: int) -> spaces.Box:
    """The Box of `FEATURES` (float32) for speeds up to `speed_cap_m_s` and rewards up to `reward_high`."""
    low = dict.fromkeys(FEATURES, 0.0) | {"speed_diff_m_s": -speed_cap_m_s}
    high = dict.fromkeys(FEATURES, 1.0) | {"headway_s": HEADWAY_CAP_S, "speed_m_s": speed_cap_m_s,
                                           "speed_diff_m_s": speed_cap_m_s, "merge_gap_s": MERGE_GAP_CAP_S,
                                           "fed_reward": reward_high, "fresh_messages": float(max_learners)}
    return spaces.Box(np.array([low[f] for f in FEATURES], dtype=np.float32),
                      np.array([high[f] for f in FEATURES], dtype=np.float32), dtype=np.float32)


def observations(app: FleetApplication, update: Update, space: spaces.Box) -> np.ndarray:
    """One row of `FEATURES` per learner of `update` (in its slot order), clipped to `space`."""
    obs = update.observation
    has_leader = np.isfinite(obs["dv"])
    merge_gap = np.where(obs["merge_known"] & obs["approaching"], np.abs(obs["merge_gap"]), MERGE_GAP_CAP_S)
    fresh = app.knowledge.fresh(update.slots, update.time_ns, app.freshness_ns)
    fresh[np.arange(update.slots.size), update.slots] = False
    columns = {
        "headway_s": np.minimum(obs["headway"], HEADWAY_CAP_S),
        "speed_m_s": obs["speed"],
        "speed_diff_m_s": np.where(has_leader, obs["dv"], 0.0),
        "has_leader": has_leader,
        "merge_gap_s": np.minimum(merge_gap, MERGE_GAP_CAP_S),
        "merge_gap_known": obs["merge_known"],
        "before_merge": obs["approaching"],
        **{name: obs["road"] == code for name, code in zip(FEATURES[7:10], _ROADS, strict=True)},
        "fed_reward": update.fed_reward,
        "fed_learning_rate": update.fed_learning_rate,
        "fed_discount": update.fed_discount,
        "fresh_messages": fresh.sum(axis=1),
    }
    rows = np.column_stack([np.asarray(columns[f], dtype=np.float32) for f in FEATURES])
    return np.clip(rows, space.low, space.high)
