"""The RL environments over real runs (SUMO, radios, learners): API conformance, determinism, and that driving
them with the learners' own actions reproduces `cosim.simulation.run` record for record."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test

from cosim.env import FEATURES, MergeEgoEnv, MergeParallelEnv
from cosim.env.observation import HEADWAY_CAP_S
from cosim.reward import headway_reward
from cosim.runconfig import RunConfig
from cosim.simulation import run
from experiments.run import config_from_args, parser
from radios.config import ConfigError


def cli_config(*args: str) -> RunConfig:
    """The RunConfig `python -m experiments.run` builds from these options (from empty tables unless they
    name a `--prior`: the env's equivalence with a run holds for any prior)."""
    return config_from_args(parser().parse_args(["--prior", "none", *args]))


V2X_20S = ("--sim-time", "20", "--seed", "3")


@pytest.fixture
def open_env():
    """Builds envs and closes every one at the end, even when a test fails."""
    envs = []

    def make(cls=MergeParallelEnv, *args, **kwargs):
        envs.append(cls(*args, **kwargs))
        return envs[-1]

    yield make
    for env in envs:
        env.close()


def comparable(record: dict) -> str:
    """A run record without its wall-clock timings."""
    return json.dumps({k: v for k, v in record.items() if k not in ("wall_s", "real_time_factor")},
                      sort_keys=True, default=str)


def play(env: MergeParallelEnv, seed: int, policy) -> list[tuple]:
    """One whole episode; `policy(agent, info, step)` gives each live agent's action. Returns every step."""
    obs, infos = env.reset(seed=seed)
    steps = [(sorted(obs), [obs[a].tolist() for a in sorted(obs)])]
    n = 0
    while env.agents:
        actions = {a: policy(a, infos[a], n) for a in env.agents}
        obs, rewards, terminated, truncated, infos = env.step(actions)
        steps.append((sorted(obs), [obs[a].tolist() for a in sorted(obs)], [rewards[a] for a in sorted(obs)],
                      [terminated[a] for a in sorted(obs)], [truncated[a] for a in sorted(obs)]))
        n += 1
    return steps


def learners_own(agent, info, step):
    return info["learner_action"]


@pytest.mark.parametrize("options", [V2X_20S, ("--sim-time", "20", "--seed", "1", "--mode", "oracle", "--t-u", "0.3",
                                                "--decision", "t_u", "--penetration", "0.6", "--safety", "off"),
                                     ("--sim-time", "20", "--seed", "2", "--mode", "oracle", "--decision", "1",
                                      "--credit", "made")])
def test_learners_own_actions_reproduce_the_run_record(options, open_env, scenario_cache):
    config = cli_config(*options)
    expected = run(config, cache_dir=scenario_cache).to_record()
    env = open_env(MergeParallelEnv, config, cache_dir=scenario_cache)
    play(env, config.seed, learners_own)
    got = env.result().to_record()
    assert got["departed"] > 0 and got["metrics"]["q_updates"] > 0
    assert comparable(got) == comparable(expected)


def test_with_a_decision_interval_the_env_steps_once_per_decision(open_env, scenario_cache):
    """`--decision 1`: messages still go every t_u, but the caller is asked only at the decisions, 1 s apart."""
    config = cli_config("--sim-time", "10", "--seed", "3", "--mode", "oracle", "--decision", "1")
    env = open_env(MergeParallelEnv, config, cache_dir=scenario_cache)
    _, infos = env.reset(seed=config.seed)
    times = [{info["time_s"] for info in infos.values()}]
    while env.agents:
        _, _, _, _, infos = env.step({a: infos[a]["learner_action"] for a in env.agents})
        times.append({info["time_s"] for info in infos.values()})
    assert all(len(t) == 1 for t in times[:-1]) and len(times) > 5
    steps = np.diff([t.pop() for t in times[:-1]])
    assert np.allclose(steps, np.round(steps)) and steps.min() >= 1.0 - 1e-9, steps


def test_box_actions_of_the_learners_accelerations_reproduce_the_run(open_env, scenario_cache):
    config = cli_config(*V2X_20S)
    expected = run(config, cache_dir=scenario_cache).to_record()
    env = open_env(MergeParallelEnv, config, action_type="box", cache_dir=scenario_cache)
    accel = (-config.traffic.max_decel_m_s2, 0.0, config.traffic.max_accel_m_s2)
    play(env, config.seed, lambda a, info, n: np.array([accel[info["learner_action"]]], dtype=np.float32))
    assert comparable(env.result().to_record()) == comparable(expected)


def test_the_callers_actions_drive_the_learners(open_env, scenario_cache):
    config = cli_config("--sim-time", "20", "--seed", "3", "--safety", "off", "--decision", "t_u")  # a step a t_u
    env = open_env(MergeParallelEnv, config, cache_dir=scenario_cache)
    speeds = {}
    for action in (0, 2):
        steps = play(env, config.seed, lambda a, info, n, action=action: action)
        speeds[action] = np.mean([row[FEATURES.index("speed_m_s")] for step in steps[-20:] for row in step[1]])
    assert speeds[0] < 1.0 < 10.0 < speeds[2]  # braking to a stand vs accelerating to the 20 m/s cap


def test_same_seed_and_actions_give_the_same_episode_after_reset(open_env, scenario_cache):
    config = cli_config(*V2X_20S)
    env = open_env(MergeParallelEnv, config, cache_dir=scenario_cache)

    def policy(agent, info, n):
        return (n + int(agent.split(".")[1])) % 3

    first = play(env, 11, policy)
    first_record = comparable(env.result().to_record())
    other = play(env, 12, policy)
    again = play(env, 11, policy)
    assert again == first and comparable(env.result().to_record()) == first_record
    assert other != first


def test_reset_without_seed_runs_the_next_seed(open_env, scenario_cache):
    config = cli_config("--sim-time", "5", "--seed", "7")
    env = open_env(MergeParallelEnv, config, cache_dir=scenario_cache)
    seeds = []
    for _ in range(2):
        env.reset()
        while env.agents:
            env.step({})
        seeds.append(env.result().config.seed)
    assert seeds == [7, 8]


def test_rewards_observations_and_infos_follow_the_documented_layout(open_env, scenario_cache):
    config = cli_config(*V2X_20S, "--reward", "capped")  # the paper's Eq. (1), which the check below computes
    env = open_env(MergeParallelEnv, config, cache_dir=scenario_cache)
    obs, infos = env.reset(seed=3)
    space = env.observation_space(env.agents[0])
    assert space.shape == (len(FEATURES),)
    h = FEATURES.index("headway_s")
    checked = 0
    while env.agents:
        live = list(env.agents)
        obs, rewards, terminated, _, infos = env.step({a: infos[a]["learner_action"] for a in live})
        for agent in env.agents:
            row = obs[agent]
            assert space.contains(row)
            ages = infos[agent]["message_age_s"]
            assert ages.shape == (len(env.agents),) and np.all(ages >= 0) and np.isinf(ages[env.agents.index(agent)])
            if row[h] < HEADWAY_CAP_S:  # a leader within the cap: the reward is Eq. (1) of the observed headway
                assert rewards[agent] == pytest.approx(float(headway_reward(np.array([row[h]]))[0]), abs=1e-5)
                checked += 1
            assert sum(row[FEATURES.index(f)] for f in ("on_highway_before", "on_ramp", "after_merge")) == 1
        assert set(terminated) >= set(env.agents)
    assert checked > 0
    radio = infos[next(iter(infos))]["radio"]
    assert radio["sent_80211p"] >= 0 and "handed_over_cellular" in radio


def test_collisions_terminate_agents_with_the_collision_reward(open_env, scenario_cache):
    config = cli_config("--sim-time", "30", "--seed", "2", "--safety", "off")
    env = open_env(MergeParallelEnv, config, cache_dir=scenario_cache)
    env.reset(seed=2)
    crashed, arrived = [], []
    while env.agents:
        _, rewards, terminated, _, infos = env.step({a: 2 for a in env.agents})  # full throttle
        for agent, done in terminated.items():
            if done:
                (crashed if infos[agent]["cause"] == "collision" else arrived).append(rewards[agent])
                assert agent not in env.agents
    assert crashed and set(crashed) == {config.app.collision_reward}
    assert env.result().metrics["collided_learners"] == len(crashed)


def test_pettingzoo_parallel_api(open_env, scenario_cache):
    env = open_env(MergeParallelEnv, cli_config("--sim-time", "10", "--seed", "4"), cache_dir=scenario_cache)
    parallel_api_test(env, num_cycles=200)


@pytest.mark.parametrize("others", ["tabular", "sumo"])
def test_gymnasium_check_env_on_the_ego_env(others, open_env, scenario_cache):
    env = open_env(MergeEgoEnv, cli_config("--sim-time", "10", "--seed", "4"), others=others,
                   cache_dir=scenario_cache)
    check_env(env, skip_render_check=True)


def test_ego_env_with_sumo_others_has_one_learner(open_env, scenario_cache):
    env = open_env(MergeEgoEnv, cli_config("--sim-time", "20", "--seed", "3"), others="sumo",
                   cache_dir=scenario_cache)
    env.reset(seed=3)
    done, heard = False, set()
    while not done:
        _, _, terminated, truncated, info = env.step(1)
        heard.add(info.get("heard_learners"))
        done = terminated or truncated
    result = env.fleet.result()
    assert result.metrics["learners"] == 1 and result.departed > 1
    assert heard <= {0, None}  # nobody else learns, so nobody else sends (None: the step the ego left)


def test_a_second_env_in_the_process_fails_until_the_first_is_closed(open_env, scenario_cache):
    config = cli_config("--sim-time", "5")
    first = open_env(MergeParallelEnv, config, cache_dir=scenario_cache)
    first.reset()
    with pytest.raises(RuntimeError, match="one simulation per process"):
        MergeParallelEnv(config, cache_dir=scenario_cache)
    first.close()
    assert run(config, cache_dir=scenario_cache).departed > 0  # libsumo released
    second = open_env(MergeParallelEnv, config, cache_dir=scenario_cache)
    second.reset()
    assert second.agents


def test_bad_input_names_what_is_accepted(open_env, scenario_cache):
    config = cli_config(*V2X_20S)
    with pytest.raises(ConfigError, match="app"):
        MergeParallelEnv(replace(config, app=None))
    with pytest.raises(ConfigError, match="action_type"):
        MergeParallelEnv(config, action_type="torque")
    env = open_env(MergeParallelEnv, config, cache_dir=scenario_cache)
    env.reset()
    with pytest.raises(ValueError, match="expected 0, 1 or 2"):
        env.step({env.agents[0]: 3})
    with pytest.raises(ValueError, match="not a live agent"):
        env.step({"nobody": 1})


def test_non_integer_actions_and_seeds_are_refused_not_rounded(open_env, scenario_cache):
    env = open_env(MergeParallelEnv, cli_config(*V2X_20S), cache_dir=scenario_cache)
    with pytest.raises(ValueError, match=r"seed: 1\.9 is not an integer >= 0"):
        env.reset(seed=1.9)
    for seed in ("2", True, -1):
        with pytest.raises(ValueError, match="is not an integer >= 0"):
            env.reset(seed=seed)
    env.reset(seed=np.int64(4))
    assert env.seed == 4
    agent = env.agents[0]
    for action in (1.7, "2", 1.0, True, np.array([1])):
        with pytest.raises(ValueError, match="is not an action: expected 0, 1 or 2"):
            env.step({agent: action})
    env.step({agent: np.int64(2)})  # an integer of numpy (what `action_space.sample()` gives) is one
