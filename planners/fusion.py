"""The paper's fusion of global planning and the DWA (§2.3, Fig. 6): ``BJADWAPlanner``.

1. **Global path.** BJA* (``planners.plan(..., method="bja_star")``) on the grid inflated by half
   the car's width (falling back to the raw grid when the inflated one disconnects start and
   goal), then post-processing (key nodes, redundant-node removal, cubic Bézier corners:
   ``planners.smoothing.smooth_path``) into the reference path, a world polyline in metres.
2. **Local tracking.** Each control step the car is projected onto the reference path (its
   progress ``s`` only moves forward, within a window), and the DWA gets the stretch of path
   ahead (for the path tangent θ_p of Eq. 10 and each rollout's local goal of Eq. 11) and the
   look-ahead point at ``s + horizon·v_max + lookahead`` (the classic DWA's goal).
3. **Global correction.** The reference path is replanned from the car's position when the car
   strays more than ``replan_deviation`` m from it, and — with the blocking movers marked as
   obstacles — when the car has been stopped with nothing admissible (or a stop command) for
   ``blocked_timeout`` s (a parked or slow mover sitting on the path).

The planner knows nothing of Gymnasium: :mod:`planners.simulation` runs it on a grid with moving
discs, and :class:`agents.expert.ExpertPolicy` wraps it for the env.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, fields

import numpy as np

from planners.api import METHODS, plan
from planners.dwa import ClassicDWA, DWAResult, ImprovedDWA, _DWABase, mover_discs
from planners.grid import GridMap
from planners.obstacles import MovingObstacles
from planners.vehicle import VehicleParams


@dataclass(frozen=True)
class FusionConfig:
    """Global planning and tracking parameters of :class:`BJADWAPlanner`.

    ``global_method``: a ``planners.METHODS`` name; ``smoothing``: post-process the global path;
    ``plan_inflation``: grid inflation (m) for global planning, ``None`` = half the car's width;
    ``lookahead`` (m): the DWA's local goal lies this far beyond the reach of its rollouts
    (``horizon × max_speed``) along the path; ``replan_deviation`` (m); ``blocked_timeout`` (s);
    ``blocker_range`` (m): movers this close to the car are marked when replanning around a blocker;
    ``goal_tolerance`` (m): the car stops within this distance of the goal.
    """

    global_method: str = "bja_star"
    smoothing: bool = True
    plan_inflation: float | None = None
    lookahead: float = 1.0
    replan_deviation: float = 1.0
    blocked_timeout: float = 4.0
    blocker_range: float = 3.0
    goal_tolerance: float = 0.5

    def __post_init__(self) -> None:
        if self.global_method not in METHODS:
            raise ValueError(
                f"FusionConfig.global_method: unknown planning method {self.global_method!r}; "
                f"choose one of {sorted(METHODS)}")
        for f in fields(self):
            val = getattr(self, f.name)
            if f.name in ("global_method", "smoothing") or val is None:
                continue
            if not (np.isfinite(val) and val >= 0):
                raise ValueError(f"FusionConfig.{f.name} must be finite and >= 0, got {val}")
        for key in ("lookahead", "replan_deviation", "blocked_timeout"):
            if getattr(self, key) <= 0:
                raise ValueError(f"FusionConfig.{key} must be > 0, got {getattr(self, key)}")


@dataclass
class FusionStep:
    """One control step of the fused planner: the command, the DWA's result, the local goal,
    the car's progress/deviation along the path and whether the path was replanned (and why)."""

    command: tuple[float, float]
    dwa: DWAResult | None
    target: np.ndarray
    progress: float
    deviation: float
    replanned: str = ""
    done: bool = False
    plan_ms: float = 0.0


def resample_polyline(points: np.ndarray, spacing: float) -> np.ndarray:
    """Insert points so that consecutive points of the polyline are at most ``spacing`` apart."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(pts) < 2:
        return pts.copy()
    seg = np.diff(pts, axis=0)
    n = np.maximum(1, np.ceil(np.hypot(seg[:, 0], seg[:, 1]) / spacing).astype(np.int64))
    parts = [pts[i] + seg[i] * (np.arange(n[i])[:, None] / n[i]) for i in range(len(seg))]
    parts.append(pts[-1:])
    return np.concatenate(parts)


def _planner_available(method: str) -> bool:
    from planners.api import get_planner

    try:
        get_planner(method)
    except ModuleNotFoundError:
        return False
    return True


class BJADWAPlanner:
    """BJA* + post-processing + improved DWA (paper §2.3), or any global method + any DWA.

    >>> planner = BJADWAPlanner(grid, VehicleParams(), dt=0.1)
    >>> planner.reset(state, goal)                 # plans the reference path
    >>> step = planner.step(state, movers)         # step.command = (v, δ)

    ``classic()`` builds the paper's baseline: A* (raw path, no post-processing) + classic DWA.
    """

    def __init__(self, grid: GridMap, vehicle: VehicleParams | None = None,
                 dwa: _DWABase | None = None, config: FusionConfig | None = None,
                 dt: float = 0.1) -> None:
        if not isinstance(grid, GridMap):
            raise ValueError(f"BJADWAPlanner needs a planners.GridMap, got {type(grid).__name__}")
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"BJADWAPlanner: control period dt must be > 0, got {dt}")
        self.grid = grid
        self.vehicle = vehicle or VehicleParams()
        self.dwa = dwa or ImprovedDWA(self.vehicle)
        self.config = config or FusionConfig()
        self.dt = float(dt)
        inflation = self.config.plan_inflation
        self._inflation = 0.5 * self.vehicle.width if inflation is None else float(inflation)
        self._plan_grid = GridMap(grid.inflated(self._inflation), grid.resolution, grid.name + "+infl")
        self.reference_path = np.empty((0, 2))
        self.goal = np.zeros(2)
        self._s = np.empty(0)
        self.progress = 0.0
        self.blocked_time = 0.0
        self.replans = 0
        self.global_plan_ms = 0.0

    @classmethod
    def classic(cls, grid: GridMap, vehicle: VehicleParams | None = None, dt: float = 0.1,
                **config: object) -> BJADWAPlanner:
        """The paper's "A* + DWA" baseline: raw A* path, classic (Fox et al.) DWA."""
        vehicle = vehicle or VehicleParams()
        cfg = FusionConfig(**{"global_method": "astar", "smoothing": False, **config})  # type: ignore
        return cls(grid, vehicle, ClassicDWA(vehicle), cfg, dt)

    # ------------------------------------------------------------------ global planning
    def plan_reference(self, start_xy: np.ndarray, goal_xy: np.ndarray,
                       extra_blocked: np.ndarray | None = None) -> np.ndarray | None:
        """The reference path (world metres) from ``start_xy`` to ``goal_xy``; ``None`` if no path.

        ``extra_blocked`` (bool mask like ``grid.blocked``) marks additional obstacles (blockers).
        """
        t0 = time.perf_counter()
        start = tuple(int(c) for c in self.grid.world_to_cell(start_xy))
        goal = tuple(int(c) for c in self.grid.world_to_cell(goal_xy))
        method = self.config.global_method
        if not _planner_available(method):
            warnings.warn(f"planning method {method!r} is not available in this build; using 'astar'",
                          RuntimeWarning, stacklevel=2)
            method = "astar"
        path = None
        for base in (self._plan_grid, self.grid):
            g = base if extra_blocked is None else base.with_blocked(extra_blocked)
            if not (g.is_free(start) and g.is_free(goal)):
                continue
            result = plan(g, start, goal, method=method)
            if result.success:
                path = self._post_process(base, result.path)
                break
        self.global_plan_ms += (time.perf_counter() - t0) * 1e3
        if path is None:
            return None
        path = np.concatenate([np.asarray(start_xy, float)[None], path[1:-1],
                               np.asarray(goal_xy, float)[None]]) if len(path) >= 2 else path
        return resample_polyline(path, 0.5 * self.grid.resolution)

    def _post_process(self, base: GridMap, cells: np.ndarray) -> np.ndarray:
        """Cell path → world polyline (post-processing of paper §2.3 when ``smoothing``)."""
        if self.config.smoothing:
            try:
                from planners.smoothing import smooth_path
            except ModuleNotFoundError:
                smooth_path = None
            if smooth_path is not None:
                res = smooth_path(self.grid, cells, clearance=self._inflation,
                                  max_curvature=self.vehicle.max_curvature)
                return np.asarray(res.path, dtype=np.float64)
        return self.grid.cell_to_world(cells)

    def set_reference(self, path: np.ndarray) -> None:
        """Track ``path`` ((N, 2) metres) from now on."""
        path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
        if len(path) == 0 or not np.all(np.isfinite(path)):
            raise ValueError("reference path must be a non-empty finite (N, 2) array")
        if len(path) == 1:
            path = np.concatenate([path, path])
        self.reference_path = path
        seg = np.hypot(*np.diff(path, axis=0).T)
        self._s = np.concatenate([[0.0], np.cumsum(seg)])
        self.progress = 0.0

    def reset(self, state: np.ndarray, goal: np.ndarray, reference_path: np.ndarray | None = None) -> None:
        """Start an episode: plan the reference path from ``state`` to ``goal`` (or use the one given)."""
        state = np.asarray(state, dtype=np.float64).reshape(5)
        self.goal = np.asarray(goal, dtype=np.float64).reshape(2)
        self.blocked_time = 0.0
        self.replans = 0
        self.global_plan_ms = 0.0
        if reference_path is None:
            reference_path = self.plan_reference(state[:2], self.goal)
            if reference_path is None:   # nothing connects: head straight for the goal
                reference_path = np.stack([state[:2], self.goal])
        self.set_reference(reference_path)

    # ------------------------------------------------------------------ tracking
    def _project(self, xy: np.ndarray) -> tuple[float, float]:
        """Progress (arc length) and distance of the car's projection, searched forward from the
        current progress (window −0.5 m … +lookahead + 2 m) so that loops are not short-cut."""
        path, s = self.reference_path, self._s
        lo = np.searchsorted(s, self.progress - 0.5, side="right") - 1
        hi = np.searchsorted(s, self.progress + 2.0 * self.config.replan_deviation + 2.0, side="right")
        lo = max(lo, 0)
        hi = min(max(hi, lo + 2), len(path))
        a = path[lo:hi - 1]
        b = path[lo + 1:hi]
        d = b - a
        l2 = np.maximum((d * d).sum(axis=1), 1e-12)
        u = np.clip(((xy - a) * d).sum(axis=1) / l2, 0.0, 1.0)
        q = a + u[:, None] * d
        dist = np.hypot(*(q - xy).T)
        k = int(np.argmin(dist))
        prog = s[lo + k] + u[k] * (s[lo + k + 1] - s[lo + k])
        return max(float(prog), self.progress), float(dist[k])

    def point_at(self, s_query: float) -> np.ndarray:
        """The reference path's point at arc length ``s_query`` (clipped to the path)."""
        s = self._s
        s_query = min(max(s_query, 0.0), float(s[-1]))
        return np.array([np.interp(s_query, s, self.reference_path[:, 0]),
                         np.interp(s_query, s, self.reference_path[:, 1])])

    def _local_path(self, s_from: float, s_to: float) -> np.ndarray:
        s = self._s
        lo = max(int(np.searchsorted(s, s_from, side="right")) - 1, 0)
        hi = min(int(np.searchsorted(s, s_to, side="left")) + 1, len(s))
        pts = self.reference_path[lo:max(hi, lo + 2)]
        if len(pts) > 60:
            pts = pts[np.linspace(0, len(pts) - 1, 60).astype(np.int64)]
        return pts

    def _blockers_mask(self, state: np.ndarray, movers: MovingObstacles | None) -> np.ndarray | None:
        """Cells covered by the movers near the car (inflated by half the car's width)."""
        pos, _, rad = mover_discs(movers)
        if len(pos) == 0:
            return None
        near = np.hypot(*(pos - state[:2]).T) - rad <= self.config.blocker_range
        if not near.any():
            return None
        res = self.grid.resolution
        ys, xs = np.mgrid[0:self.grid.height, 0:self.grid.width]
        centres = np.stack([(xs + 0.5) * res, (ys + 0.5) * res], axis=-1)
        mask = np.zeros(self.grid.shape, dtype=bool)
        for p, r in zip(pos[near], rad[near], strict=True):
            mask |= np.hypot(*(centres - p).transpose(2, 0, 1)) <= r + self._inflation + 0.5 * res
        car = self.grid.world_to_cell(state[:2])
        if self.grid.in_bounds(car):
            mask[car[1], car[0]] = False
        return mask

    def step(self, state: np.ndarray, movers: MovingObstacles | None = None) -> FusionStep:
        """One control step: the command ``(v, δ)`` for the car in ``state`` among ``movers``."""
        t0 = time.perf_counter()
        cfg = self.config
        state = np.asarray(state, dtype=np.float64).reshape(5)
        if len(self.reference_path) == 0:
            raise ValueError("BJADWAPlanner.step called before reset(state, goal)")
        replanned = ""
        if np.hypot(*(state[:2] - self.goal)) <= cfg.goal_tolerance:
            return FusionStep((0.0, float(state[4])), None, self.goal.copy(), self.progress, 0.0,
                              done=True, plan_ms=(time.perf_counter() - t0) * 1e3)
        self.progress, deviation = self._project(state[:2])
        if deviation > cfg.replan_deviation:
            new = self.plan_reference(state[:2], self.goal)
            if new is not None:
                self.set_reference(new)
                self.replans += 1
                replanned = "deviation"
                self.progress, deviation = self._project(state[:2])
        if self.blocked_time >= cfg.blocked_timeout:
            self.blocked_time = 0.0
            mask = self._blockers_mask(state, movers)
            if mask is not None:
                new = self.plan_reference(state[:2], self.goal, extra_blocked=mask)
                if new is not None:
                    self.set_reference(new)
                    self.replans += 1
                    replanned = "blocked"
                    self.progress, deviation = self._project(state[:2])
        ahead = self.dwa.config.horizon * self.vehicle.max_speed + cfg.lookahead   # beyond every rollout
        target = self.point_at(self.progress + ahead)
        local = self._local_path(self.progress - 0.5, self.progress + ahead + 1.0)
        result = self.dwa.control(state, self.grid, target, local, movers, self.goal, cfg.goal_tolerance)
        stopped = abs(state[3]) < 0.05 and result.command[0] < 0.05
        self.blocked_time = self.blocked_time + self.dt if (result.braking or stopped) else 0.0
        return FusionStep(result.command, result, target, self.progress, deviation, replanned,
                          plan_ms=(time.perf_counter() - t0) * 1e3)
