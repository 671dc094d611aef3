"""A Gymnasium single-agent view of the merge: one ego learner steered by the caller.

The ego is the first learner to depart in the run. The other learners drive by their own tabular
Q-learner (`others="tabular"`: from the run's `--prior`, e.g. a model of `experiments.train`, else
learning from scratch as in a run), or there are none and SUMO drives every other vehicle
(`others="sumo"`). The episode ends when the ego arrives or collides (terminated) or the run ends
(truncated); observations, actions and rewards are the parallel env's (`cosim.env.parallel`). Infos are
the parallel env's with the per-agent array of message ages summed up in fixed-size scalars (vector envs
stack infos): `heard_learners` (learners on the road it holds a message from) and `newest_message_age_s`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from cosim.env.parallel import MergeParallelEnv
from cosim.runconfig import RunConfig
from radios.config import ConfigError

OTHERS = ("tabular", "sumo")


class MergeEgoEnv(gym.Env):
    """One ego learner of a run of `config`; `reset(seed=s)` starts run s (the next seed without one)."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": []}

    def __init__(self, config: RunConfig, *, others: str = "tabular", action_type: str = "discrete",
                 cache_dir: Path | None = None) -> None:
        if others not in OTHERS:
            raise ConfigError("others", others, f"one of {', '.join(OTHERS)}")
        self.fleet = MergeParallelEnv(config, action_type=action_type, cache_dir=cache_dir,
                                      max_learners=1 if others == "sumo" else None)
        self.observation_space = self.fleet.observation_space("ego")
        self.action_space = self.fleet.action_space("ego")
        self.ego: str | None = None

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        obs, infos = self.fleet.reset(seed=seed, options=options)
        if not obs:
            raise RuntimeError(f"no learner departed in run {self.fleet.seed}: lengthen sim_time_s")
        app = self.fleet.simulation.app  # the first to depart: the lowest radio node id
        self.ego = min(obs, key=app.fleet.node_of.__getitem__)
        return obs[self.ego], _scalar_info(infos[self.ego])

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        if self.ego is None or self.ego not in self.fleet.agents:
            raise RuntimeError("step() after the episode ended: reset() first")
        obs, rewards, terminated, truncated, infos = self.fleet.step({self.ego: action})
        ego = self.ego
        return obs[ego], rewards[ego], terminated[ego], truncated[ego], _scalar_info(infos[ego])

    def close(self) -> None:
        self.fleet.close()


def _scalar_info(info: dict[str, Any]) -> dict[str, Any]:
    """`info` with its `message_age_s` array replaced by two scalars (absent when the ego just left)."""
    if "message_age_s" not in info:
        return info
    ages = info["message_age_s"]
    heard = ages[np.isfinite(ages)]
    return {k: v for k, v in info.items() if k != "message_age_s"} | {
        "heard_learners": int(heard.size), "newest_message_age_s": float(heard.min()) if heard.size else np.inf}
