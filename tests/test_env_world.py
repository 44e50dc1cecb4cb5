"""The world model: static rectangles, collisions, IDM traffic, spawns, sensors, layouts, driving."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import bjadwa_env
from bjadwa_env.config import TrafficConfig
from bjadwa_env.core.geometry import merge_blocked_cells
from bjadwa_env.core.physics import World
from bjadwa_env.core.traffic import BOX, FLOW, Lanes, Traffic
from planners.geometry import point_at
from planners.grid import GridMap
from planners.vehicle import rollout, step

ROOT = Path(__file__).resolve().parents[1]
IDS = list(bjadwa_env.ENV_IDS)
NO_MOVERS = {
    "bjadwa/Oncoming-v0": {"max_oncoming": 0},
    "bjadwa/Crossing-v0": {"cars_per_lane": 0},
    "bjadwa/Mixed-v0": {"movers": 0},
    "bjadwa/GridMap-v0": {"movers": 0},
}


def pursuit(u, lookahead: float = 1.0, speed: float = 0.5) -> np.ndarray:
    """Pure pursuit of the reference path (a blind test driver: it ignores the movers)."""
    st = u.ego_state
    px, py = point_at(u._path, u._cum, u._s + lookahead)
    alpha = (np.arctan2(py - st[1], px - st[0]) - st[2] + np.pi) % (2 * np.pi) - np.pi
    return u.command_to_action(speed, np.arctan2(2 * u.vehicle.wheelbase * np.sin(alpha), lookahead))


def predictive(u, horizon: float = 3.0, margin: float = 0.15) -> np.ndarray:
    """Pure pursuit whose speed is the fastest of (1, 0.7, 0.4, 0) m/s whose 3 s rollout keeps clear
    of every mover predicted at constant velocity (speed-only: it never steers around them)."""
    st = u.ego_state
    a_pursuit = pursuit(u)
    delta = u.action_to_command(a_pursuit)[1]
    steps = int(round(horizon / u.dt))
    cmds = np.array([[v, delta] for v in (1.0, 0.7, 0.4, 0.0)])
    traj = rollout(st, cmds, steps, u.vehicle.as_array(), u.dt)
    m = u.movers
    pred = m.predict((np.arange(steps) + 1) * u.dt)
    for i in range(len(cmds)):
        d = np.hypot(traj[i, :, None, 0] - pred[:, :, 0], traj[i, :, None, 1] - pred[:, :, 1])
        if np.all(d > m.radii[None] + u.vehicle.radius + margin):
            return u.command_to_action(*cmds[i])
    return u.command_to_action(0.0, delta)


@pytest.mark.parametrize("env_id", ["bjadwa/Oncoming-v0", "bjadwa/Crossing-v0"])
def test_road_scenes_are_solvable_by_waiting(env_id):
    """With the default traffic a driver that only waits (constant-velocity prediction) succeeds; in
    Oncoming it has to stop for the oncoming cars at least once (the paper's behaviour)."""
    env = gym.make(env_id)
    u = env.unwrapped
    for seed in range(3):
        env.reset(seed=seed)
        speeds = []
        while True:
            _, _, te, tr, info = env.step(predictive(u))
            speeds.append(u.ego_state[3])
            if te or tr:
                break
        assert info["is_success"], info
        if env_id == "bjadwa/Oncoming-v0":
            assert min(speeds[20:]) < 0.05   # stopped and waited after setting off


@pytest.mark.parametrize("seed", range(5))
def test_merged_rectangles_cover_blocked_cells_exactly(seed):
    blocked = np.random.default_rng(seed).random((37, 23)) < 0.3
    rects = merge_blocked_cells(blocked)
    cover = np.zeros(blocked.shape, dtype=int)
    for x0, y0, x1, y1 in rects:
        cover[y0:y1, x0:x1] += 1
    assert np.array_equal(cover, blocked.astype(int))   # exact union, disjoint


def test_merged_rectangles_are_few_on_a_real_map():
    grid = GridMap.from_movingai(ROOT / "data/movingai/street/Boston_0_256.map")
    rects = merge_blocked_cells(grid.blocked)
    cover = np.zeros(grid.shape, dtype=int)
    for x0, y0, x1, y1 in rects:
        cover[y0:y1, x0:x1] += 1
    assert np.array_equal(cover, grid.blocked.astype(int))
    assert len(rects) < grid.blocked.sum() / 5


def test_ego_is_stepped_with_the_planners_bicycle_model():
    env = gym.make("bjadwa/Mixed-v0")
    env.reset(seed=0)
    u = env.unwrapped
    for a in np.random.default_rng(0).uniform(-1, 1, (50, 2)):
        before = u.ego_state
        _, _, te, _, _ = env.step(a)
        expected = step(before, u.action_to_command(a), u.vehicle, u.dt)
        assert np.array_equal(u.ego_state, expected)
        if te:
            break


@pytest.mark.parametrize("env_id", IDS)
def test_pursuit_reaches_goal_without_movers(env_id):
    """The reference path is drivable by the car within the registered time limit."""
    env = gym.make(env_id, config=NO_MOVERS[env_id])
    u = env.unwrapped
    for seed in range(3):
        env.reset(seed=seed)
        total = 0.0
        while True:
            _, r, te, tr, info = env.step(pursuit(u))
            total += r
            if te or tr:
                break
        assert info["is_success"] and info["collision"] == "none", info
        assert info["reward_terms"]["goal"] == u.config.reward.goal
        assert info["progress"] > 0.95 and info["min_clearance"] > 0.0
        assert total > 0.9 * info["path_length"]


def test_static_collision_while_moving():
    env = gym.make("bjadwa/Mixed-v0", config={"movers": 0})
    env.reset(seed=0)
    while True:   # full speed, steering hard left: hits a block or the map wall
        _, r, te, tr, info = env.step(np.array([1.0, 1.0], dtype=np.float32))
        if te or tr:
            break
    assert te and info["collision"] == "static" and info["collision_ego_moving"]
    assert info["reward_terms"]["collision"] == env.unwrapped.config.reward.collision
    assert info["clearance_static"] == 0.0


def test_physics_substeps_catch_a_fast_car_tunnelling_through_a_wall():
    """At 25 m/s the car moves 2.5 m per 0.1 s step: one contact check per step misses the 1 m wall
    around the map, the swept check (physics_substeps) catches it."""
    cfg = {"map": str(ROOT / "data/movingai/mapf/empty-8-8.map"), "movers": 0,
           "vehicle": {"max_speed": 25.0, "max_accel": 1000.0}}
    result = {}
    for substeps in (1, 20):
        env = gym.make("bjadwa/GridMap-v0", config={**cfg, "physics_substeps": substeps})
        env.reset(seed=0)
        u = env.unwrapped
        u._state[:] = [6.9, 4.5, 0.0, 0.0, 0.0]    # nose 0.75 m before the wall at x = 8 m, heading +x
        _, _, te, _, info = env.step(u.command_to_action(25.0, 0.0))
        result[substeps] = (info["collision"], te, u.ego_state[0])
    assert result[1][0] == "none" and result[1][2] - 0.35 > 9.0    # jumped clean over the wall
    assert result[20][0] == "static" and result[20][1]


def _stop_in_main_road(yield_to_ego: bool, seed: int):
    """Drive the ego up the Crossing side road into the +x lane and stop there."""
    env = gym.make("bjadwa/Crossing-v0", max_episode_steps=2000,
                   config={"traffic": {"yield_to_ego": yield_to_ego}})
    env.reset(seed=seed)
    u = env.unwrapped
    lane_y = u.traffic.lanes.p0[0, 1]
    info = {}
    while True:
        speed = 0.0 if u.ego_state[1] <= lane_y else 1.0
        _, _, te, tr, info = env.step(u.command_to_action(speed, 0.0))
        if te or tr:
            return env, info


def test_traffic_hits_a_stopped_ego_not_at_fault():
    hits = [_stop_in_main_road(False, seed)[1] for seed in range(3)]
    stopped = [h for h in hits if h["collision"] == "moving" and not h["collision_ego_moving"]]
    assert stopped, hits


@pytest.mark.parametrize("seed", range(3))
def test_yielding_traffic_stops_behind_the_ego(seed):
    env, info = _stop_in_main_road(True, seed)
    # never hit while standing: either the time limit came with cars queued behind the ego, or the
    # ego was hit while still moving into the lane (its own fault)
    assert not (info["collision"] == "moving" and not info["collision_ego_moving"]), info
    if info["collision"] == "none":
        u = env.unwrapped
        snap = u.movers
        near = np.hypot(*(snap.positions - u.ego_state[:2]).T) < 2.0
        assert np.any(near & (np.hypot(*snap.velocities.T) < 0.05))


def _lane_world(v_des: list[float], s0: list[float], cfg: TrafficConfig):
    grid = GridMap(np.zeros((8, 60), dtype=bool), 0.5, "road")
    lanes = Lanes.build([(-0.35, 2.0, 30.35, 2.0, FLOW)])
    m = len(v_des)
    t = Traffic(lanes, np.zeros(m, dtype=np.int64), np.full(m, BOX), np.tile([0.35, 0.2], (m, 1)), cfg)
    for i in range(m):
        t.place(i, s0[i], v_des[i], v_des[i])
    t.next_gap[:] = np.inf   # no spawns
    world = World(grid, 0.7, 0.4, t)
    ego = np.array([-50.0, -50.0, 0.0, 0.0, 0.0])
    world.sync(ego, t)
    return t, world, ego


def test_idm_follower_keeps_its_gap_and_pymunk_moves_the_bodies():
    t, world, ego = _lane_world([0.8, 0.2], [0.0, 4.0], TrafficConfig())
    gaps = []
    for _ in range(600):
        before = t.pos.copy()
        t.update(ego, (0.35, 0.2), 0.1)
        vel = t.vel.copy()
        world.step(ego, t, 0.1)
        np.testing.assert_allclose(t.pos, before + vel * 0.1, atol=1e-12)   # pymunk integrated it
        gaps.append(t.pos[1, 0] - t.pos[0, 0] - 0.7)
        if not t.active.all():
            break
    assert min(gaps) > 0.3            # never closer than most of the jam distance s0 = 0.4 m
    assert t.speed[0] == pytest.approx(0.2, abs=0.02)   # the follower settles at the leader's speed


def test_flows_spawn_and_despawn():
    env = gym.make("bjadwa/Crossing-v0", max_episode_steps=3000)
    env.reset(seed=2)
    u = env.unwrapped
    t = u.traffic
    pool = len(t)
    stop = u.command_to_action(0.0, 0.0)
    spawns = despawns = 0
    was = t.active.copy()
    lane_y = t.lanes.p0[:, 1]
    for _ in range(1500):
        env.step(stop)
        spawns += int(np.count_nonzero(t.active & ~was))
        despawns += int(np.count_nonzero(was & ~t.active))
        was = t.active.copy()
        assert 0 < t.active.sum() <= pool
        snap = u.movers
        assert np.all(np.abs(snap.velocities[:, 1]) < 1e-12)   # main-road traffic is horizontal
        lower = np.isclose(snap.positions[:, 1], lane_y[0])
        assert np.all(lower | np.isclose(snap.positions[:, 1], lane_y[1]))   # on their lanes
        assert np.all(snap.velocities[lower, 0] >= 0) and np.all(snap.velocities[~lower, 0] <= 0)
    # 150 s at >= 0.5 m/s: each 21 m lane is driven through several times by its pool of 8
    assert spawns > pool and despawns > pool


@pytest.mark.parametrize("config", [
    {"map": "map5", "endpoints": "random"},
    {"map": "map4", "endpoints": "random", "movers": 15},
    {"map": str(ROOT / "data/movingai/mapf/room-32-32-4.map"), "movers": 12},
])
def test_generated_start_and_goal_are_valid(config):
    env = gym.make("bjadwa/GridMap-v0", config=config)
    u = env.unwrapped
    for seed in range(15):
        _, info = env.reset(seed=seed)
        g = u.grid
        path_cells = g.world_to_cell(u.reference_path)
        assert not g.blocked[path_cells[:, 1], path_cells[:, 0]].any()
        assert info["clearance_static"] > 0.0 and info["clearance_moving"] > 0.0
        snap = u.movers
        d_goal = np.hypot(*(snap.positions - u.goal).T) - snap.radii
        assert np.all(d_goal > u.vehicle.radius)   # the goal is not inside a mover
        assert np.hypot(*(u.reference_path[-1] - u.reference_path[0])) >= u.config.min_goal_distance - 1e-9


@pytest.mark.parametrize("env_id", IDS)
def test_numba_lidar_matches_pymunk_segment_queries(env_id):
    envs = [gym.make(env_id, config={"observation": {"lidar_backend": b, "lidar_beams": 48}})
            for b in ("numba", "pymunk")]
    obs = [e.reset(seed=7)[0] for e in envs]
    actions = np.random.default_rng(7).uniform(-1, 1, (200, 2)).astype(np.float32)
    for a in actions:
        out = [e.step(a) for e in envs]
        np.testing.assert_allclose(out[0][0], out[1][0], atol=1e-6)
        if out[0][2] or out[0][3]:
            # at reset the ego sits on a cell centre, often heading along a diagonal: beams through
            # exact lattice corners hit by the grid rule, while pymunk may miss them by rounding
            obs = [e.reset()[0] for e in envs]
            assert np.count_nonzero(~np.isclose(obs[0], obs[1], atol=1e-6)) <= 4


def test_oncoming_path_swerves_into_the_oncoming_lane():
    env = gym.make("bjadwa/Oncoming-v0")
    env.reset(seed=0)
    u = env.unwrapped
    lane_y = u.traffic.lanes.p0[0, 1]
    centre_line = lane_y + 0.5 * u.config.lane_width
    path = u.reference_path
    assert path[:, 1].min() < centre_line < u.ego_state[1]
    assert np.all(u.movers.velocities[:, 0] < 0)   # oncoming: towards the ego
    # it keeps to the ego's lane until it has to swerve ("corners" smoothing: no shortcuts)
    first = np.flatnonzero(u.grid.blocked[-2])[0] * u.grid.resolution    # first parked obstacle
    early = path[:, 0] < first - 2.0
    assert early.sum() > 10 and np.allclose(path[early, 1], u.ego_state[1])


@pytest.mark.parametrize("obs_type", ["flat", "dict"])
def test_render_rgb_array_and_debug_rollouts(obs_type):
    env = gym.make("bjadwa/Mixed-v0", render_mode="rgb_array", config={"observation": {"type": obs_type}})
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    u = env.unwrapped
    st = u.ego_state
    t = np.linspace(0, 3, 20)
    fan = np.stack([np.column_stack([st[0] + t, st[1] + k * t]) for k in (-1, 0, 1)])
    u.set_debug_rollouts(fan)
    assert not np.array_equal(frame, env.render())
    with pytest.raises(ValueError, match="rollouts"):
        u.set_debug_rollouts(np.zeros((3,)))


def test_render_interface_trail_rollouts_and_time():
    env = gym.make("bjadwa/Oncoming-v0", render_mode="rgb_array")
    env.reset(seed=0)
    u = env.unwrapped
    start = u.ego_state[:2]
    assert u.trail.shape == (1, 2) and np.array_equal(u.trail[0], start)
    assert u.debug_rollouts is None and u.elapsed_time == 0.0
    for _ in range(3):
        env.step(u.command_to_action(1.0, 0.0))
    assert u.trail.shape == (4, 2) and np.array_equal(u.trail[-1], u.ego_state[:2])
    assert u.elapsed_time == pytest.approx(3 * u.dt)
    u.set_debug_rollouts(np.zeros((2, 5, 3)))
    r = u.debug_rollouts
    assert r.shape == (2, 5, 2) and not r.flags.writeable
    env.close()
    plain = gym.make("bjadwa/Oncoming-v0").unwrapped
    plain.reset(seed=0)
    assert plain.trail.shape == (0, 2)                  # recorded only when rendering


def test_render_human_headless():
    env = gym.make("bjadwa/Oncoming-v0", render_mode="human")
    env.reset(seed=0)
    env.step(env.action_space.sample())
    assert env.render() is None
    env.close()


def test_record_video_writes_a_file(tmp_path):
    pytest.importorskip("moviepy")
    from gymnasium.wrappers import RecordVideo

    folder = tmp_path / "videos"
    env = RecordVideo(gym.make("bjadwa/Oncoming-v0", render_mode="rgb_array", max_episode_steps=15),
                      str(folder), episode_trigger=lambda ep: True, disable_logger=True)
    env.reset(seed=0)
    done = False
    while not done:
        _, _, te, tr, _ = env.step(env.action_space.sample())
        done = te or tr
    env.close()
    videos = list(folder.glob("*.mp4"))
    assert videos and videos[0].stat().st_size > 1000


def test_patrol_movers_stay_on_their_lines_and_off_obstacles():
    from planners.geometry import point_obstacle_distance

    env = gym.make("bjadwa/Mixed-v0", max_episode_steps=5000, config={"movers": 12})
    env.reset(seed=3)
    u = env.unwrapped
    t, g = u.traffic, u.grid
    lanes = t.lanes
    stop = u.command_to_action(0.0, 0.0)
    reversals = 0
    last_dir = t.dirn.copy()
    for _ in range(1500):
        _, _, te, tr, _ = env.step(stop)
        if te or tr:
            break
        s = np.einsum("ij,ij->i", t.pos - lanes.p0[t.lane], lanes.u[t.lane])
        rel = t.pos - lanes.p0[t.lane]
        off = np.abs(lanes.u[t.lane, 0] * rel[:, 1] - lanes.u[t.lane, 1] * rel[:, 0])
        assert np.all(off < 1e-9)                                   # on its line
        assert np.all((s > -0.1) & (s < lanes.length[t.lane] + 0.1))   # within its ends (+ one step)
        for i in range(len(t)):
            clear = point_obstacle_distance(g.blocked, g.clearance, *t.pos[i], g.resolution, 1.0)
            assert clear >= t.ext[i, 0]
        reversals += int(np.count_nonzero(t.dirn != last_dir))
        last_dir = t.dirn.copy()
        speeds = np.hypot(*t.vel.T)
        assert np.all(speeds <= t.v_des + 1e-9)
    assert reversals > 0


def test_mover_snapshot_carries_patrol_lines_and_movers_stay_on_them():
    """Mixed's patrolling movers report their patrol line (flows none), and every mover's centre
    stays on its line (within one step's travel of the ends) while it drives back and forth."""
    env = gym.make("bjadwa/Mixed-v0")
    env.reset(seed=3)
    u = env.unwrapped
    for _ in range(60):
        movers = u.movers
        ends = movers.patrol_ends
        assert len(movers) > 0 and np.all(np.isfinite(ends))
        a, b = ends[:, :2], ends[:, 2:]
        d = b - a
        length = np.hypot(*d.T)
        s = np.sum((movers.positions - a) * d, axis=1) / length
        lateral = np.abs(d[:, 0] * (movers.positions[:, 1] - a[:, 1])
                         - d[:, 1] * (movers.positions[:, 0] - a[:, 0])) / length
        assert np.all(lateral < 1e-6)
        assert np.all((s > -0.1) & (s < length + 0.1))
        env.step(env.action_space.sample() * 0.0)
    env.close()
    env = gym.make("bjadwa/Oncoming-v0")
    env.reset(seed=0)
    for _ in range(40):
        env.step(env.action_space.sample() * 0.0)
    movers = env.unwrapped.movers
    assert len(movers) > 0 and np.all(np.isnan(movers.patrol_ends))
    env.close()
