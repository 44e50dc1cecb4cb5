"""``BjadwaEnv``: the Gymnasium env every scenario specialises.

A scenario subclass supplies its config class, the map diagonal (for the observation scale) and
``_generate(rng) -> Layout`` — the grid, start and goal cells, the start heading and the movers —
for each episode. This class does the rest: the reference path (``planners.plan``), the pymunk
world, the ego's bicycle model (``planners.vehicle.step_state``, the function the DWA predicts
with), the movers' driver model, lidar, reward, termination and rendering.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from bjadwa_env.action import action_type
from bjadwa_env.config import EnvConfig, from_dict, merge_kwargs
from bjadwa_env.core.geometry import ego_clearance, lidar_scan
from bjadwa_env.core.physics import World
from bjadwa_env.core.reference import plan_reference, project
from bjadwa_env.core.rewards import reward_terms
from bjadwa_env.core.traffic import Traffic
from bjadwa_env.core.view import EnvView, read_only
from bjadwa_env.observation import observation_type
from planners.geometry import arc_lengths, point_at
from planners.grid import GridMap, release_caches
from planners.obstacles import MovingObstacles
from planners.vehicle import step_state

#: clearances (``info["clearance"]``, ``info["min_clearance"]``) are exact up to this distance (m)
CLEARANCE_CAP = 3.0
#: the ego counts as moving at a collision when its speed exceeds this (m/s)
MOVING_SPEED = 1e-3
#: arc-length window (m) around the previous projection searched for the new one
PROJECTION_WINDOW = 2.0
#: attempts at generating a layout with a reachable goal before giving up
MAX_LAYOUT_ATTEMPTS = 200


@dataclass
class Layout:
    """One episode's world: grid, start/goal cells, start heading (``None``: along the path), the
    movers (already placed) and, per flow lane, the spawn-gap and speed ranges."""

    grid: GridMap
    start: tuple[int, int]
    goal: tuple[int, int]
    heading: float | None
    traffic: Traffic
    spawn_gap: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    spawn_speed: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))


class BjadwaEnv(gym.Env):
    """Base class of the bjadwa scenarios (see the subclasses for the classic-control docs)."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["human", "rgb_array"], "render_fps": 10}
    config_class: ClassVar[type[EnvConfig]] = EnvConfig

    def __init__(self, render_mode: str | None = None, config: dict[str, Any] | EnvConfig | None = None,
                 **config_kwargs: Any):
        """``config``: a dict of the scenario's config keys (nested) or its config dataclass;
        keyword arguments are shorthand for top-level keys (``gym.make(id, movers=3)``)."""
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, "
                             f"got {render_mode!r}")
        self.render_mode = render_mode
        self.config = from_dict(self.config_class, merge_kwargs(self.config_class, config, config_kwargs))
        cfg = self.config
        self.vehicle = cfg.vehicle.params()
        self.dt = float(cfg.dt)
        # frames are one control period apart (RecordVideo and human mode play them in real time)
        self.metadata = {**type(self).metadata, "render_fps": max(1, round(1.0 / self.dt))}
        self._limits = self.vehicle.as_array()
        self.action_type = action_type(cfg.action, cfg.vehicle)
        self.action_space = self.action_type.space
        self.observation_type = observation_type(cfg.observation, cfg.vehicle, self._map_diagonal())
        self.observation_space = self.observation_type.space
        self._half = (0.5 * self.vehicle.length, 0.5 * self.vehicle.width)
        self._lidar = np.zeros(cfg.observation.lidar_beams)
        self._world: World | None = None
        self._renderer = None
        self._debug_rollouts: np.ndarray | None = None
        self._state = np.zeros(5)
        self._views: tuple[np.ndarray, ...] | None = None     # see _read_only_arrays
        self._path_cache: dict[tuple, tuple[GridMap, np.ndarray | None]] = {}

    @classmethod
    def default_config(cls) -> dict[str, Any]:
        """The scenario's defaults as a nested dict (highway-env style); edit and pass it as
        ``config=``."""
        return dataclasses.asdict(cls.config_class())

    # ------------------------------------------------------------------ scenario hooks
    def _map_diagonal(self) -> float:
        raise NotImplementedError

    def _generate(self, rng: np.random.Generator) -> Layout:
        raise NotImplementedError

    # ------------------------------------------------------------------ the contract
    @property
    def grid(self) -> GridMap:
        """The episode's occupancy grid (metres via ``grid.resolution``)."""
        return self._layout.grid

    @property
    def ego_state(self) -> np.ndarray:
        """A fresh ``(5,)`` float64 ``(x, y, heading, speed, steering)`` (``planners.vehicle`` layout)."""
        return self._state.copy()

    @property
    def movers(self) -> MovingObstacles:
        """Snapshot of the active moving obstacles."""
        return self.traffic.snapshot()

    @property
    def goal(self) -> np.ndarray:
        """Goal point ``(2,)`` in metres (a fresh array)."""
        return self.goal_array.copy()

    @property
    def reference_path(self) -> np.ndarray:
        """The planned global path ``(N, 2)`` in metres (a fresh array)."""
        return self._path.copy()

    @property
    def view(self) -> EnvView:
        """This step as its readers see it, read-only, without copies (:class:`EnvView`): the ego
        state, goal, reference path with its arc lengths and the ego's projection on it, lidar,
        movers and grid. The observation types read the env through it."""
        state, goal, path, cum, lidar = self._read_only_arrays()
        return EnvView(state, goal, path, cum, self._s, self._lat, self._tan, lidar, self.traffic,
                       self._layout.grid)

    def _read_only_arrays(self) -> tuple[np.ndarray, ...]:
        """Read-only views of the ego state, goal, reference path, its arc lengths and the lidar,
        made once per episode (``step`` changes these arrays in place; ``reset`` makes new ones)."""
        if self._views is None:
            self._views = tuple(read_only(a) for a in (self._state, self.goal_array, self._path, self._cum,
                                                       self._lidar))
        return self._views

    @property
    def trail(self) -> np.ndarray:
        """The ego's driven positions since ``reset`` as a fresh ``(N, 2)`` array (m), one per step;
        recorded only when the env renders (``render_mode`` set), otherwise empty."""
        return np.array(self._trail, dtype=np.float64).reshape(-1, 2)

    @property
    def debug_rollouts(self) -> np.ndarray | None:
        """The candidate trajectories ``(n, T, 2)`` of :meth:`set_debug_rollouts`, read-only, or ``None``."""
        return None if self._debug_rollouts is None else read_only(self._debug_rollouts)

    @property
    def elapsed_time(self) -> float:
        """Simulated time since ``reset`` (s): steps taken × ``dt``."""
        return self._t * self.dt

    def action_to_command(self, action: np.ndarray) -> tuple[float, float]:
        """``(v_cmd, δ_cmd)`` for an action (see ``bjadwa_env.action``)."""
        return self.action_type.to_command(action)

    def command_to_action(self, v: float, delta: float) -> np.ndarray:
        """The float32 ``(2,)`` action commanding speed ``v`` and steering ``delta``."""
        return self.action_type.to_action(v, delta)

    def set_debug_rollouts(self, rollouts: np.ndarray | None) -> None:
        """Candidate trajectories ``(n, T, >=2)`` (x, y first) to draw on the next frames; ``None`` clears."""
        if rollouts is None:
            self._debug_rollouts = None
            return
        r = np.asarray(rollouts, dtype=np.float64)
        if r.ndim == 2:
            r = r[None]
        if r.ndim != 3 or r.shape[2] < 2:
            raise ValueError(f"rollouts must be (n, T, >=2) with x, y first, got shape {r.shape}")
        self._debug_rollouts = r[:, :, :2].copy()

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        if options:
            raise ValueError(f"reset options are not supported, got keys {sorted(options)}")
        for _ in range(MAX_LAYOUT_ATTEMPTS):
            layout = self._generate(self.np_random)
            path = self._plan(layout)
            if path is not None and len(path) >= 2:
                break
        else:
            raise ValueError(f"{type(self).__name__}: no reachable goal in {MAX_LAYOUT_ATTEMPTS} generated "
                             f"layouts (last: start {layout.start}, goal {layout.goal} on map "
                             f"{layout.grid.name!r}); check the map and the config")
        self._layout = layout
        self.traffic = layout.traffic
        self._spawn_gap = layout.spawn_gap
        self._spawn_speed = layout.spawn_speed
        self._draw_spawns(np.ones(len(self.traffic.lanes.length), dtype=bool))
        self._path = np.ascontiguousarray(path)
        self._cum = arc_lengths(self._path)
        self.goal_array = self._path[-1].copy()
        heading = layout.heading
        if heading is None:   # along the path: towards its point 0.5 m (of arc) ahead
            px, py = point_at(self._path, self._cum, min(0.5, 0.5 * float(self._cum[-1])))
            heading = float(np.arctan2(py - self._path[0, 1], px - self._path[0, 0]))
        self._state = np.array([self._path[0, 0], self._path[0, 1], heading, 0.0, 0.0])
        self._views = None
        world = self._world
        if world is None or world.grid is not layout.grid or not world.matches(self.traffic):
            world = World(layout.grid, self.vehicle.length, self.vehicle.width, self.traffic)
        world.sync(self._state, self.traffic)
        self._world = world
        self._check_start(*world.ego_contacts())
        self._s = 0.0
        self._s_max = 0.0
        self._lat = 0.0
        self._tan = heading
        self._t = 0
        self._debug_rollouts = None
        self._trail = [(self._state[0], self._state[1])] if self.render_mode is not None else []
        self._scan()
        c_static, c_moving = self._clearances()
        self._min_clearance = min(c_static, c_moving)
        obs = self.observation_type.observe(self)
        info = self._info(False, "none", False, c_static, c_moving, {})
        if self.render_mode == "human":
            self.render()
        return obs, info

    def step(self, action: np.ndarray):
        v_cmd, d_cmd = self.action_type.to_command(action)
        state = self._state
        v0, d0 = state[3], state[4]
        self.traffic.update(state, self._half, self.dt)
        if self.traffic.spawned.any():
            self._draw_spawns(self.traffic.spawned)
        substeps = self.config.physics_substeps
        if substeps == 1:
            step_state(state, v_cmd, d_cmd, self._limits, self.dt, state)
            self._world.step(state, self.traffic, self.dt)
            hit_static, hit_moving = self._world.ego_contacts()
        else:
            before = state.copy()
            step_state(state, v_cmd, d_cmd, self._limits, self.dt, state)
            hit_static, hit_moving = self._world.advance(before, state, self.traffic, self.dt, substeps)
        self._t += 1
        if self.render_mode is not None:
            self._trail.append((state[0], state[1]))
        s, lat, tan = project(self._path, self._cum, state[0], state[1], self._s, PROJECTION_WINDOW)
        self._s, self._lat, self._tan = s, lat, tan
        gained = max(0.0, s - self._s_max)
        self._s_max = max(self._s_max, s)
        dist = float(np.hypot(state[0] - self.goal_array[0], state[1] - self.goal_array[1]))
        collided = hit_static or hit_moving
        collision = "moving" if hit_moving else ("static" if hit_static else "none")
        reached = (not collided) and dist <= self.config.goal_tolerance
        self._scan()
        c_static, c_moving = self._clearances()
        self._min_clearance = min(self._min_clearance, c_static, c_moving)
        terms = reward_terms(self.config.reward, gained, reached, collided, state[3] - v0, state[4] - d0,
                             self.vehicle.max_accel * self.dt, self.vehicle.max_steer_rate * self.dt)
        reward = float(sum(terms.values()))
        ego_moving = bool(collided and abs(state[3]) > MOVING_SPEED)
        obs = self.observation_type.observe(self)
        info = self._info(reached, collision, ego_moving, c_static, c_moving, terms, dist)
        info["cost"] = self._cost(collided, info["clearance"])
        if self.render_mode == "human":
            self.render()
        return obs, reward, bool(reached or collided), False, info

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        if self._renderer is None:
            from bjadwa_env.render import Renderer

            self._renderer = Renderer(self.render_mode, self.metadata["render_fps"])
        return self._renderer.draw(self)

    def close(self):
        """Close the renderer and free what the env's grids hold in caches (the pymunk world, the
        planned paths, free cells, distance fields, search buffers); ``reset`` rebuilds them."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        grids = {id(g): g for g, _ in self._path_cache.values()}
        layout = getattr(self, "_layout", None)
        if layout is not None:
            grids[id(layout.grid)] = layout.grid
        for g in (getattr(self, "_base_grid", None), getattr(self, "_grid", None)):
            if isinstance(g, GridMap):
                grids[id(g)] = g
        for g in grids.values():
            release_caches(g)
        self._path_cache.clear()
        self._world = None

    def __getstate__(self) -> dict[str, Any]:
        """Copies (``copy.deepcopy``, ``pickle``) leave the renderer out; a copy draws its own."""
        state = self.__dict__.copy()
        state["_renderer"] = None
        state["_views"] = None      # views of this env's arrays would unpickle as detached copies
        return state

    # ------------------------------------------------------------------ internals
    def _plan(self, layout: Layout) -> np.ndarray | None:
        """The reference path, cached per (grid object, start, goal): scenarios with a fixed map and
        fixed endpoints plan once."""
        key = (id(layout.grid), layout.start, layout.goal)
        hit = self._path_cache.get(key)
        if hit is not None and hit[0] is layout.grid:
            return hit[1]
        cfg = self.config
        path = plan_reference(layout.grid, layout.start, layout.goal, cfg.planner, cfg.plan_inflation,
                              self.vehicle.max_curvature, cfg.smooth_path)
        if len(self._path_cache) >= 256:
            self._path_cache.clear()
        self._path_cache[key] = (layout.grid, path)
        return path

    def _check_start(self, hit_static: bool, hit_moving: bool) -> None:
        """A ``ValueError`` naming the keys when the car, standing at the start, already touches an
        obstacle or a mover (every episode would end in a collision on its first step)."""
        if not (hit_static or hit_moving):
            return
        v = self.config.vehicle
        what = "an obstacle (or the map's edge)" if hit_static else "a mover"
        keys = "'vehicle.length' / 'vehicle.width'" + (f", 'resolution' ({self.config.resolution} m)"
                                                       if hasattr(self.config, "resolution") else "")
        raise ValueError(f"{type(self).__name__}: the car ({v.length} m x {v.width} m) does not fit at the "
                         f"scenario's start: standing there it touches {what}; check the config keys {keys}")

    def _draw_spawns(self, lanes: np.ndarray) -> None:
        t = self.traffic
        rng = self.np_random
        for ln in np.flatnonzero(lanes):
            if ln < len(self._spawn_gap):
                t.next_gap[ln] = rng.uniform(*self._spawn_gap[ln])
                t.next_speed[ln] = rng.uniform(*self._spawn_speed[ln])

    def _scan(self) -> None:
        if len(self._lidar) == 0:
            return
        st = self._state
        rng = self.config.observation.lidar_range
        if self.config.observation.lidar_backend == "pymunk":
            self._world.lidar(st[0], st[1], st[2], len(self._lidar), rng, self._lidar)
        else:
            t = self.traffic
            lidar_scan(self._layout.grid.blocked, self._layout.grid.resolution, st[0], st[1], st[2], rng,
                       t.pos, t.ang, t.ext, t.kind, t.active, self._lidar)

    def _clearances(self) -> tuple[float, float]:
        st = self._state
        t = self.traffic
        g = self._layout.grid
        return ego_clearance(g.blocked, g.resolution, st[0], st[1], st[2], self._half[0], self._half[1],
                             t.pos, t.ang, t.ext, t.kind, t.active, CLEARANCE_CAP)

    def _cost(self, collided: bool, clearance: float) -> float:
        """Safety-Gymnasium's per-step cost: 1.0 on a collision, or (``config.cost.clearance_margin``
        > 0) while the clearance is below the margin; else 0."""
        margin = self.config.cost.clearance_margin
        return 1.0 if collided or (margin > 0 and clearance < margin) else 0.0

    def _info(self, reached: bool, collision: str, ego_moving: bool, c_static: float, c_moving: float,
              terms: dict[str, float], dist: float | None = None) -> dict[str, Any]:
        st = self._state
        if dist is None:
            dist = float(np.hypot(st[0] - self.goal_array[0], st[1] - self.goal_array[1]))
        length = float(self._cum[-1])
        return {
            "is_success": bool(reached),
            "collision": collision,
            "collision_ego_moving": ego_moving,
            "progress": float(min(1.0, self._s_max / length)) if length > 0 else 1.0,
            "distance_to_goal": dist,
            "clearance": float(min(c_static, c_moving)),
            "clearance_static": float(c_static),
            "clearance_moving": float(c_moving),
            "min_clearance": float(self._min_clearance),
            "reward_terms": terms,
            "arc_length": float(self._s),
            "lateral_error": float(self._lat),
            "path_length": length,
            "time": self._t * self.dt,
            "n_movers": int(self.traffic.active.sum()),
            "cost": 0.0,
        }
