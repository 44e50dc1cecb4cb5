"""Observation features against hand computation; reference-path options."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from planners import METHODS, validate_path
from planners.geometry import point_at


def _ego_frame(u, p):
    x, y, phi = u.ego_state[:3]
    d = np.asarray(p) - [x, y]
    return np.array([d[0] * np.cos(phi) + d[1] * np.sin(phi), -d[0] * np.sin(phi) + d[1] * np.cos(phi)])


def test_flat_features_match_hand_computation():
    env = gym.make("bjadwa/Mixed-v0", config={"observation": {"path_points": 3, "lidar_beams": 8}})
    env.reset(seed=2)
    u = env.unwrapped
    cfg = u.config.observation
    for a in np.random.default_rng(2).uniform(-0.3, 1, (40, 2)):
        obs, _, te, tr, info = env.step(a)
        if te or tr:
            break
    st = u.ego_state
    assert obs.shape == (6 + 2 * 3 + 8,)
    assert obs[0] == pytest.approx(st[3] / u.vehicle.max_speed, abs=1e-6)
    assert obs[1] == pytest.approx(st[4] / u.vehicle.max_steer, abs=1e-6)
    assert obs[2] == pytest.approx(np.clip(info["lateral_error"] / cfg.max_tracking_error, -1, 1), abs=1e-6)
    w, h = u.grid.extent
    np.testing.assert_allclose(obs[4:6], _ego_frame(u, u.goal) / np.hypot(w, h), atol=1e-6)
    for k in range(3):
        view = u.view
        s = info["arc_length"] + (k + 1) * cfg.path_spacing
        p = point_at(view.reference_path, view.path_arc_lengths, s)
        expected = np.clip(_ego_frame(u, p) / 3.0, -1, 1)
        np.testing.assert_allclose(obs[6 + 2 * k:8 + 2 * k], expected, atol=1e-6)
    np.testing.assert_allclose(obs[12:], np.minimum(u.view.lidar / cfg.lidar_range, 1.0), atol=1e-6)
    # the lateral error is the signed distance to the path
    d = np.min(np.hypot(*(u.reference_path - st[:2]).T))
    assert abs(info["lateral_error"]) == pytest.approx(d, abs=0.02)


def test_dict_movers_are_nearest_first_in_ego_frame():
    cfg = {"observation": {"type": "dict", "movers": 4, "mover_range": 30.0}}
    env = gym.make("bjadwa/Mixed-v0", config=cfg)
    obs, _ = env.reset(seed=5)
    u = env.unwrapped
    rows = obs["movers"].reshape(4, 5)
    snap = u.movers
    order = np.argsort(np.hypot(*(snap.positions - u.ego_state[:2]).T))
    for r, j in enumerate(order[:4]):
        np.testing.assert_allclose(rows[r, :2], _ego_frame(u, snap.positions[j]) / 30.0, atol=1e-6)
        assert rows[r, 4] == 1.0
    few = gym.make("bjadwa/Mixed-v0", config={"movers": 2, "observation": {"type": "dict", "movers": 4}})
    obs, _ = few.reset(seed=0)
    rows = obs["movers"].reshape(4, 5)
    assert np.all(rows[2:] == 0.0) and np.all(rows[:2, 4] == 1.0)


def test_lidar_sees_a_mover_placed_in_front():
    env = gym.make("bjadwa/Mixed-v0", config={"movers": 1, "observation": {"lidar_beams": 4}})
    env.reset(seed=0)
    u = env.unwrapped
    st = u.ego_state
    t = u.traffic
    t.pos[0] = st[:2] + 2.0 * np.array([np.cos(st[2]), np.sin(st[2])])
    u._scan()
    assert u._lidar[0] == pytest.approx(2.0 - t.ext[0, 0], abs=1e-9)


@pytest.mark.parametrize("planner", ["dijkstra", "bidirectional_astar"])
def test_any_planner_gives_the_reference_path(planner):
    env = gym.make("bjadwa/Mixed-v0", config={"planner": planner, "smooth_path": "none"})
    env.reset(seed=0)
    path = env.unwrapped.reference_path
    ref = gym.make("bjadwa/Mixed-v0", config={"smooth_path": "none"})
    ref.reset(seed=0)
    length = np.sum(np.hypot(*np.diff(path, axis=0).T))
    assert length == pytest.approx(np.sum(np.hypot(*np.diff(ref.unwrapped.reference_path, axis=0).T)))


@pytest.mark.parametrize("planner", sorted(METHODS))
def test_every_registered_planner_gives_a_free_path(planner):
    env = gym.make("bjadwa/Mixed-v0", config={"planner": planner, "smooth_path": "none"})
    env.reset(seed=0)
    u = env.unwrapped
    path = u.reference_path
    cells = u.grid.world_to_cell(path).astype(np.int64)
    ok, reason = validate_path(u.grid.blocked, cells)
    assert ok, reason
    np.testing.assert_allclose(path[0], u.ego_state[:2])
    np.testing.assert_allclose(path[-1], u.goal)


def test_smoothing_shortens_and_keeps_clear():
    raw = gym.make("bjadwa/Mixed-v0", config={"smooth_path": "none", "movers": 0})
    smooth = gym.make("bjadwa/Mixed-v0", config={"movers": 0})
    _, i_raw = raw.reset(seed=0)
    _, i_smooth = smooth.reset(seed=0)
    assert i_smooth["path_length"] < i_raw["path_length"]
    u = smooth.unwrapped
    g = u.grid
    from planners.geometry import point_obstacle_distance

    clear = min(point_obstacle_distance(g.blocked, g.clearance, x, y, g.resolution, 2.0)
                for x, y in u.reference_path)
    assert clear >= u.config.plan_inflation - 1e-9   # 0.4 m: shortcuts and curves keep the car's clearance
