"""``BjadwaEnv.view``: the read-only interface the observation types read the env through."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from bjadwa_env.core.view import EnvView


def test_view_is_read_only_and_follows_the_env():
    env = gym.make("bjadwa/Crossing-v0", config={"observation": {"type": "conflict", "lidar_beams": 8}})
    obs, info = env.reset(seed=3)
    u = env.unwrapped
    for _ in range(5):
        obs, _, terminated, truncated, info = env.step(np.array([0.5, 0.0], np.float32))
        assert not (terminated or truncated)
    view = u.view
    assert isinstance(view, EnvView)
    np.testing.assert_array_equal(view.ego_state, u.ego_state)
    np.testing.assert_array_equal(view.goal, u.goal)
    np.testing.assert_array_equal(view.reference_path, u.reference_path)
    assert view.path_arc_lengths[0] == 0.0 and view.path_arc_lengths[-1] == pytest.approx(info["path_length"])
    assert view.arc_length == info["arc_length"] and view.lateral_error == info["lateral_error"]
    assert view.lidar.shape == (8,) and view.grid is u.grid
    for name in ("ego_state", "goal", "reference_path", "path_arc_lengths", "lidar"):
        with pytest.raises(ValueError, match="read-only"):
            getattr(view, name)[0] = 0.0
    with pytest.raises(AttributeError):
        view.arc_length = 1.0
    # the observation is the observation of the view, and reading it changes nothing
    again = u.observation_type.read(view)
    for key in obs:
        np.testing.assert_array_equal(again[key], obs[key])
    state = u.ego_state
    env.step(np.array([0.5, 0.0], np.float32))
    assert not np.array_equal(u.ego_state, state)            # the view of a later step moved on
    env.close()
