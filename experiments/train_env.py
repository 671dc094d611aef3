"""`python -m experiments.train_env --episodes K [run options]`: learners trained through the RL env, with a curve.

Independent Q-learners with one shared table (parameter sharing, as Flow trains one policy for all its RL
vehicles): every agent of `cosim.env.MergeParallelEnv` acts epsilon-greedily on the table at its own
discrete state (the env's `infos[agent]["state"]`) and updates it from its own transitions only, treating
the other vehicles as part of the environment; what it hears over the radios reaches it only through
its state. Episode k runs seed `--seed` + k. Prints one line per episode: agent steps, mean reward per
agent step, learners that crashed and arrived. The run options are `experiments.run`'s (`--mode`,
`--safety`, `--reward`, ...); the vehicles' own tabular learners (from empty tables unless `--prior` names
a model) keep learning underneath as in a run, but drive only through the actions taken here.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cosim.env import MergeParallelEnv
from experiments.cli import ArgumentParser, number, run_cli
from experiments.run import add_run_options, config_from_args

MAX_EPISODES = 10_000


def parser() -> ArgumentParser:
    p = ArgumentParser(prog="python -m experiments.train_env", description=__doc__.splitlines()[0])
    add_run_options(p)
    p.add_argument("--episodes", type=number(1, MAX_EPISODES, integer=True), default=5, help="episodes (>= 1)")
    p.add_argument("--epsilon", type=number(0, 1), default=0.1, help="exploration rate (0 to 1)")
    p.add_argument("--alpha", type=number(0, 1, strict_low=True), default=0.1, help="learning rate (0 to 1]")
    p.add_argument("--gamma", type=number(0, 1), default=0.9, help="discount factor (0 to 1)")
    p.set_defaults(sim_time=60.0, prior="none")  # the actions are this table's, not a trained model's
    return p


@dataclass
class SharedQ:
    """One Q-table over the env's discrete states, updated by every agent's own transitions."""

    q: np.ndarray
    alpha: float
    gamma: float
    epsilon: float
    rng: np.random.Generator

    def act(self, states: np.ndarray) -> np.ndarray:
        """Epsilon-greedy actions (ties to the lowest action) at `states`."""
        greedy = self.q[states].argmax(axis=1)
        explore = self.rng.random(states.size) < self.epsilon
        return np.where(explore, self.rng.integers(0, self.q.shape[1], states.size), greedy)

    def update(self, state: np.ndarray, action: np.ndarray, reward: np.ndarray, next_state: np.ndarray,
               terminal: np.ndarray) -> None:
        """Q(s, a) += alpha (r + gamma max Q(s', .) - Q(s, a)), no bootstrap past a terminal step."""
        target = reward + np.where(terminal, 0.0, self.gamma * self.q[np.where(terminal, 0, next_state)].max(axis=1))
        np.add.at(self.q, (state, action), self.alpha * (target - self.q[state, action]))


def episode(env: MergeParallelEnv, learner: SharedQ, seed: int) -> dict[str, float]:
    """One episode through the env; the learning-curve row."""
    _, infos = env.reset(seed=seed)
    steps, reward_sum, crashed, arrived = 0, 0.0, 0, 0
    start = time.perf_counter()
    while env.agents:
        agents = list(env.agents)
        state = np.array([infos[a]["state"] for a in agents], dtype=np.int64)
        action = learner.act(state)
        _, rewards, terminated, _, infos = env.step(dict(zip(agents, action.tolist(), strict=True)))
        reward = np.array([rewards[a] for a in agents])
        # No bootstrap past a crash or an arrival (nor from an agent truncated without a last state).
        done = np.array([terminated[a] or "state" not in infos[a] for a in agents])
        next_state = np.array([infos[a].get("state", 0) for a in agents], dtype=np.int64)
        learner.update(state, action, reward, next_state, done)
        steps += len(agents)
        reward_sum += float(reward.sum())
        crashed += sum(infos[a]["cause"] == "collision" for a in agents if terminated[a])
        arrived += sum(infos[a]["cause"] == "arrival" for a in agents if terminated[a])
    return {"seed": seed, "agent_steps": steps, "mean_reward": reward_sum / steps if steps else float("nan"),
            "crashed": crashed, "arrived": arrived, "wall_s": time.perf_counter() - start}


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    config = config_from_args(args)
    assert config.app is not None
    learner = SharedQ(np.zeros((config.app.states.n_states, 3)), float(args.alpha), float(args.gamma),
                      float(args.epsilon), np.random.default_rng(int(args.seed)))
    env = MergeParallelEnv(config)
    try:
        print("episode seed agent_steps mean_reward crashed arrived wall_s")
        for k in range(int(args.episodes)):
            row = episode(env, learner, int(args.seed) + k)
            print(f"{k:7d} {row['seed']:4d} {row['agent_steps']:11d} {row['mean_reward']:11.4f} "
                  f"{row['crashed']:7d} {row['arrived']:7d} {row['wall_s']:6.1f}")
    finally:
        env.close()
    return 0


if __name__ == "__main__":
    sys.exit(run_cli("experiments.train_env", main))

