"""The scenarios, one module each."""

from bjadwa_env.envs.base import BjadwaEnv
from bjadwa_env.envs.crossing import CrossingEnv
from bjadwa_env.envs.gridmap import GridMapEnv
from bjadwa_env.envs.mixed import MixedEnv
from bjadwa_env.envs.oncoming import OncomingEnv

__all__ = ["BjadwaEnv", "CrossingEnv", "GridMapEnv", "MixedEnv", "OncomingEnv"]
