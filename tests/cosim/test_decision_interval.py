"""`AppConfig.decision_s` and `credit` on real SUMO: learners decide every decision_s, talk every t_u."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from cosim.appconfig import AppConfig
from cosim.simulation import assemble
from experiments.configs import build_config
from radios.config import ConfigError


def _simulation(decision_s: float | None, credit: str = "chosen", sim_time_s: float = 12.0):
    config = build_config("oracle", sim_time_s=sim_time_s, seed=3)
    return assemble(replace(config, app=replace(config.app, decision_s=decision_s, credit=credit)))


@pytest.mark.parametrize(("fields", "name"), [({"decision_s": 0.25}, "decision_s"), ({"decision_s": 0.0}, "decision_s"),
                                              ({"credit": "both"}, "credit")])
def test_bad_settings_are_refused_naming_the_field(fields, name):
    with pytest.raises(ConfigError, match=name):
        AppConfig(t_u_s=0.1, **fields)


def test_learners_decide_every_second_and_send_every_t_u():
    decisions: list[int] = []
    sim = _simulation(1.0)
    app = sim.app
    assert app is not None
    sim.kernel.hooks.stepped.append(lambda kin: decisions.append(app.last_update.time_ns)
                                    if app.last_update is not None and app.last_update.time_ns == kin.time_ns
                                    else None)
    sim.kernel.run()
    every_t_u = _simulation(None)
    every_t_u.kernel.run()
    gaps = np.diff(decisions)
    assert len(decisions) >= 10 and (gaps == 1_000_000_000).all()
    assert app._updates == every_t_u.app._updates  # observed and sent every t_u either way
    assert len(decisions) == -(-app._updates // 10)
    assert every_t_u.app.totals.updates > 5 * app.totals.updates > 0  # ~10x fewer Q-updates


def test_credit_made_takes_the_action_nearest_the_speed_change_made():
    sim = _simulation(1.0, credit="made", sim_time_s=2.0)
    app = sim.app
    assert app is not None
    slots = app.learner.add(5, np.random.default_rng(0))
    app._grow_slot_arrays(app.learner.capacity)
    app.prev_state[slots] = 0
    app.prev_action[slots] = 2  # all chose "accelerate"
    app.decided_speed[slots] = 10.0
    app._credit_made(slots, np.array([11.5, 10.0, 8.5, 6.0, 10.7]))
    assert app.prev_action[slots].tolist() == [2, 1, 0, 0, 1]
    sim.kernel.close()


def test_credit_shielded_keeps_the_action_chosen_where_only_the_floor_or_the_top_speed_held_the_speed():
    """Decelerate at a standstill and accelerate at the top speed stay credited as chosen under `shielded`
    (`made` credits both "keep speed", so a standstill's decelerate entry never learns); a speed the layer
    capped is credited as under `made`."""
    credited = {}
    for credit in ("made", "shielded"):
        sim = _simulation(1.0, credit=credit, sim_time_s=2.0)
        app = sim.app
        assert app is not None
        slots = app.learner.add(5, np.random.default_rng(0))
        app._grow_slot_arrays(app.learner.capacity)
        app.prev_state[slots] = 0
        app.prev_action[slots] = [0, 2, 0, 2, 2]  # decelerate, accelerate, decelerate, accelerate, accelerate
        top = app.max_speed_m_s
        app.decided_speed[slots] = [0.0, top, 0.5, 10.0, 10.0]
        app._credit_made(slots, np.array([0.0, top, 0.0, 10.0, 11.5]))  # the 4th was held by the layer
        credited[credit] = app.prev_action[slots].tolist()
        sim.kernel.close()
    assert credited["made"] == [1, 1, 1, 1, 2]
    assert credited["shielded"] == [0, 2, 0, 1, 2]
    assert AppConfig(decision_s=1.0, credit="shielded").decision_label == "1s-shielded"
