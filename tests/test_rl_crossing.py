"""The ``"conflict"`` observation (time to conflict with the ego's heading line) and the Crossing
cloning options (helper rl5)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import bjadwa_env  # noqa: F401  (registers the envs)
from bjadwa_env.observation import _mover_conflicts


def conflicts_of(state, pos, vel, radius, half_w=0.2, horizon=10.0, rng=10.0, v_scale=2.0, k=None):
    pos, vel = np.asarray(pos, float), np.asarray(vel, float)
    out = np.zeros((k or len(pos), 7), dtype=np.float32)
    _mover_conflicts(out, np.asarray(state, float), pos, vel, np.ones(len(pos), bool),
                     np.full(len(pos), float(radius)), np.array([half_w, horizon, rng, v_scale]))
    return out


def test_conflict_features_of_a_crossing_mover_match_hand_computation():
    # ego at the origin heading +x, standing; a mover 5 m ahead, 2 m to the right, moving left
    # (+y) at 1 m/s: corridor half width 0.2 + 0.3 = 0.5, so it is inside from t = 1.5 s to 2.5 s
    out = conflicts_of([0, 0, 0, 0, 0], [[5.0, -2.0]], [[0.0, 1.0]], radius=0.3)[0]
    closing = 2.0 / np.hypot(5.0, 2.0) / 2.0      # -(p . v_rel) / |p| / v_scale
    np.testing.assert_allclose(out, [0.15, 0.25, 0.5, 1.0, closing, 0.2, 0.5], atol=1e-6)


def test_conflict_features_are_in_the_ego_frame():
    # the same scene rotated by 90 degrees (ego heading +y) gives the same features
    a = conflicts_of([0, 0, 0, 0.4, 0], [[5.0, -2.0]], [[0.0, 1.0]], radius=0.3)
    b = conflicts_of([1.0, 2.0, 0.5 * np.pi, 0.4, 0], [[1.0 + 2.0, 2.0 + 5.0]], [[-1.0, 0.0]], radius=0.3)
    np.testing.assert_allclose(a, b, atol=1e-6)


def test_a_mover_that_has_crossed_or_runs_parallel_has_no_conflict():
    # rows come nearest first: 5 m, 5.4 m, 6 m
    out = conflicts_of([0, 0, 0, 0, 0], [[5.0, 2.0], [3.0, 4.0], [6.0, 0.1]],
                       [[0.0, 1.0], [1.0, 0.0], [1.0, 0.0]], radius=0.3)
    np.testing.assert_allclose(out[0, :4], [1, 1, 0, 0])       # parallel, outside the corridor
    np.testing.assert_allclose(out[1, :4], [1, 1, 0, 0])       # left the corridor already
    np.testing.assert_allclose(out[2, :4], [0, 1, 1, 1])       # parallel, inside: in conflict all along
    # a mover beyond the horizon: entry time saturates, no conflict flag
    far = conflicts_of([0, 0, 0, 0, 0], [[5.0, -30.0]], [[0.0, 1.0]], radius=0.3)[0]
    assert far[0] == 1.0 and far[3] == 0.0


def test_conflict_observation_in_the_env_follows_the_mover_rows():
    env = gym.make("bjadwa/Crossing-v0", config={"observation": {"type": "conflict", "movers": 4}})
    obs, _ = env.reset(seed=7)
    assert set(obs) == {"state", "movers", "conflicts"} and obs["conflicts"].shape == (28,)
    dict_env = gym.make("bjadwa/Crossing-v0", config={"observation": {"type": "dict", "movers": 4}})
    ref, _ = dict_env.reset(seed=7)
    for _ in range(40):
        action = np.array([0.2, 0.0], dtype=np.float32)
        obs, *_ = env.step(action)
        ref, *_ = dict_env.step(action)
        assert env.observation_space.contains(obs)
        np.testing.assert_array_equal(obs["movers"], ref["movers"])   # the "dict" part is unchanged
        np.testing.assert_array_equal(obs["state"], ref["state"])
        movers, conflicts = obs["movers"].reshape(4, 5), obs["conflicts"].reshape(4, 7)
        assert np.all(conflicts[movers[:, 4] == 0] == 0)              # absent rows stay zero
        # the closing speed is the relative velocity's component towards the ego
        present = movers[:, 4] == 1
        p, v = movers[present, :2] * 10.0, movers[present, 2:4] * 2.0
        closing = -(p * v).sum(1) / np.linalg.norm(p, axis=1) / 2.0
        np.testing.assert_allclose(conflicts[present, 4], np.clip(closing, -1, 1), atol=1e-5)
    # a traffic car crosses the side road within the horizon in this dense scene
    assert obs["conflicts"].reshape(4, 7)[:, 3].any()


def test_conflict_observation_config_is_validated():
    with pytest.raises(ValueError, match="conflict_horizon"):
        gym.make("bjadwa/Crossing-v0", config={"observation": {"type": "conflict", "conflict_horizon": 0}})
    with pytest.raises(ValueError, match="type"):
        gym.make("bjadwa/Crossing-v0", config={"observation": {"type": "ttc"}})
    # the default observation is still the flat Box
    assert isinstance(gym.make("bjadwa/Crossing-v0").observation_space, gym.spaces.Box)
