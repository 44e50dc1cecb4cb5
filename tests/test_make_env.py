"""``agents.envs.make_env``: the one env constructor of ``agents``."""

from __future__ import annotations

import pytest

from agents.envs import make_env


def test_make_env_is_one_constructor_with_clear_errors():
    with pytest.raises(ValueError, match="unknown env id 'bjadwa/Nowhere-v0'"):
        make_env("bjadwa/Nowhere-v0")
    with pytest.raises(ValueError, match="must be a string"):
        make_env(3)
    env = make_env("Pendulum-v1", {}, frames=1)          # an empty config is not passed on
    assert env.observation_space.shape == (3,)
    env.close()
    config = {"observation": {"lidar_beams": 4}}
    env = make_env("bjadwa/Oncoming-v0", config, frames=2, render_mode="rgb_array")
    assert env.observation_space.shape == (2 * (6 + 10 + 4),) and env.unwrapped.render_mode == "rgb_array"
    config["observation"]["lidar_beams"] = 9                # the env holds a copy
    assert env.unwrapped.config.observation.lidar_beams == 4
    env.close()


def test_there_is_one_make_env():
    import agents.evaluation
    import agents.training

    assert agents.evaluation.make_env is make_env and agents.training.make_env is make_env
