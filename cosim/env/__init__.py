"""The co-simulation as reinforcement-learning environments (PettingZoo parallel, Gymnasium single-agent).

Needs the `env` extra (`pip install -e '.[env]'`); nothing else in the package imports this one.
"""

from cosim.env.ego import MergeEgoEnv
from cosim.env.observation import FEATURES
from cosim.env.parallel import MergeParallelEnv

__all__ = ["FEATURES", "MergeEgoEnv", "MergeParallelEnv"]
