"""The global path of the fusion (paper §2.3, Fig. 6): BJA* on the inflated grid, the
post-processing into the reference path, and the reference the car tracks.

:class:`GlobalPath` plans (:meth:`GlobalPath.plan`): BJA* (or any ``planners.METHODS`` name) on the
grid inflated by half the car's width — first with its one-cell passages closed
(:func:`narrow_cells`) when that way round is not much longer, falling back to the raw grid when
the inflated one disconnects start and goal — then the post-processing
(:func:`planners.smoothing.smooth_path`: key nodes, redundant-node removal, cubic Bézier corners)
and the elastic band (:func:`planners.smoothing.relax_path`) into a dense world polyline. A replan
around marked cells (blockers, sweeps, a closed stretch) is post-processed on the grid with those
cells blocked, so the smoothing's shortcuts cannot cut back through them.

It also holds the current :class:`planners.fusion.reference.ReferencePath`, the car's progress
along it, and the rules a detour must pass before it replaces the reference.
"""

from __future__ import annotations

import time

import numpy as np

from planners.api import plan
from planners.fusion.config import FusionConfig
from planners.fusion.reference import ReferencePath
from planners.geometry import arc_lengths, point_at, wrap_angle
from planners.grid import GridMap
from planners.smoothing import relax_path, resample_polyline, smooth_path
from planners.vehicle import VehicleParams


def narrow_cells(blocked: np.ndarray) -> np.ndarray:
    """Free cells of one-cell passages: blocked (or the map edge) on both sides, left and right or
    above and below."""
    pad = np.pad(np.asarray(blocked, dtype=bool), 1, constant_values=True)
    lr = pad[1:-1, :-2] & pad[1:-1, 2:]
    ud = pad[:-2, 1:-1] & pad[2:, 1:-1]
    return ~blocked & (lr | ud)


def _with_free(grid: GridMap, source: np.ndarray, cells: tuple[tuple[int, int], ...]) -> GridMap:
    """``grid`` with the in-bounds ``(x, y)`` cells freed where ``source`` has them free."""
    mask = grid.blocked.copy()
    for x, y in cells:
        if 0 <= x < grid.width and 0 <= y < grid.height and not source[y, x]:
            mask[y, x] = False
    return GridMap(mask, grid.resolution, grid.name)


class GlobalPath:
    """Global planning and the tracked reference path of one car on one grid.

    ``reference`` is the path being tracked (``None`` before the first), ``progress`` the car's
    arc length along it (it only moves forward, see :meth:`track`) and ``deviation`` its distance
    from it at the last :meth:`track`; ``replans`` counts the references adopted by
    :meth:`adopt`, ``plan_ms`` the time spent planning; ``last_sharp_turn`` is the largest
    deflection (rad) of a corner the post-processing of the last plan had to leave sharp.
    """

    def __init__(self, grid: GridMap, vehicle: VehicleParams, config: FusionConfig) -> None:
        self.grid = grid
        self.vehicle = vehicle
        self.config = config
        inflation = config.plan_inflation
        #: the inflation of the planning grid (m)
        self.inflation = 0.5 * vehicle.width if inflation is None else float(inflation)
        self._plan_grid = GridMap(grid.inflated(self.inflation), grid.resolution, grid.name + "+infl")
        self._wide_grid: GridMap | None = None
        if config.avoid_narrow:
            narrow = narrow_cells(self._plan_grid.blocked)
            if narrow.any():
                self._wide_grid = GridMap(self._plan_grid.blocked | narrow, grid.resolution,
                                          grid.name + "+wide")
        self.goal = np.zeros(2)
        self.reference: ReferencePath | None = None
        self.progress = 0.0
        self.deviation = 0.0
        self.replans = 0
        self.plan_ms = 0.0
        self.last_sharp_turn = 0.0

    def start(self, goal: np.ndarray) -> None:
        """A new episode towards ``goal``: the counters start afresh."""
        self.goal = np.asarray(goal, dtype=np.float64).reshape(2)
        self.replans = 0
        self.plan_ms = 0.0

    # ------------------------------------------------------------------ planning
    def plan(self, start_xy: np.ndarray, goal_xy: np.ndarray,
             extra_blocked: np.ndarray | None = None) -> np.ndarray | None:
        """The reference path (world metres) from ``start_xy`` to ``goal_xy``; ``None`` if no path.

        ``extra_blocked`` (bool mask like ``grid.blocked``) marks additional obstacles (blockers).
        """
        t0 = time.perf_counter()
        start = tuple(int(c) for c in self.grid.world_to_cell(start_xy))
        goal = tuple(int(c) for c in self.grid.world_to_cell(goal_xy))
        method = self.config.global_method
        path = None
        relax_grid = self.grid
        if extra_blocked is not None:         # the marked cells, but the car's and the goal's stay open
            relax_grid = _with_free(self.grid.with_blocked(extra_blocked), self.grid.blocked, (start, goal))
        bases = [self._plan_grid, self.grid]
        if self._wide_grid is not None:
            bases.insert(0, self._wide_grid)
        for base in bases:
            g = base if extra_blocked is None else base.with_blocked(extra_blocked)
            if base is self._wide_grid:       # the car's own cell and the goal's stay open
                g = _with_free(g, self._plan_grid.blocked, (start, goal))
            if not (g.is_free(start) and g.is_free(goal)):
                continue
            opts = ({"jump_links": self.config.jump_links, "straighten": self.config.straighten,
                     "weight": self.config.bja_weight} if method in ("bja_star", "bja_star_1") else {})
            result = plan(g, start, goal, method=method, **opts)
            if not result.success:
                continue
            if base is self._wide_grid:
                # the way round the one-cell passages only if it is at most 1.5x (+2 cells) as long
                ref = self._plan_grid
                if extra_blocked is not None:
                    ref = ref.with_blocked(extra_blocked)
                if ref.is_free(start) and ref.is_free(goal):
                    if result.length > 1.5 * plan(ref, start, goal, method="astar").length + 2.0:
                        continue
            # post-processed on the grid with the extra obstacles too: its shortcuts must not cut
            # back through the blockers the path was planned around
            path, self.last_sharp_turn = self._post_process(relax_grid, result.path)
            break
        self.plan_ms += (time.perf_counter() - t0) * 1e3
        if path is None:
            return None
        path = np.concatenate([np.asarray(start_xy, float)[None], path[1:-1],
                               np.asarray(goal_xy, float)[None]]) if len(path) >= 2 else path
        path = resample_polyline(path, min(0.25, 0.5 * self.grid.resolution))
        if self.config.relax_clearance > 0:
            # the elastic band: relaxed away from the obstacles and, when given, the marked cells
            relaxed = relax_path(relax_grid, path, self.config.relax_clearance)
            path = resample_polyline(relaxed, min(0.25, 0.5 * self.grid.resolution))
        return path

    def _post_process(self, grid: GridMap, cells: np.ndarray) -> tuple[np.ndarray, float]:
        """Cell path → world polyline (post-processing of paper §2.3 when ``smoothing``, its line of
        sight and corner clearance checked on ``grid``) and the largest deflection (rad) of a corner
        the smoothing had to leave sharp (0 if none)."""
        if self.config.smoothing:
            res = smooth_path(grid, cells, clearance=self.inflation, max_curvature=self.vehicle.max_curvature)
            sharp = [abs(c.deflection) for c in res.sharp_corners]
            return np.asarray(res.path, dtype=np.float64), max(sharp, default=0.0)
        return grid.cell_to_world(cells), 0.0

    # ------------------------------------------------------------------ the tracked reference
    def set_reference(self, path: np.ndarray) -> None:
        """Track ``path`` ((N, 2) metres) from its start on."""
        self.reference = ReferencePath(path)
        self.progress = 0.0

    def adopt(self, path: np.ndarray, xy: np.ndarray | None = None) -> None:
        """Replace the reference by a replanned ``path`` (counted in ``replans``) and, with ``xy``,
        track the car there on it."""
        self.set_reference(path)
        self.replans += 1
        if xy is not None:
            self.track(xy)

    def track(self, xy: np.ndarray) -> float:
        """Project the car at ``xy`` onto the reference: updates ``progress`` and ``deviation`` and
        returns the deviation (m)."""
        assert self.reference is not None
        ref = self.reference
        self.progress, self.deviation = ref.project(xy, self.progress, self.config.replan_deviation)
        return self.deviation

    @property
    def remaining(self) -> float:
        """Arc length (m) of the reference still ahead of the car."""
        assert self.reference is not None
        return self.reference.length - self.progress

    # ------------------------------------------------------------------ detours
    def acceptable_detour(self, state: np.ndarray, path: np.ndarray) -> bool:
        """A detour around movers is taken only if the car can drive into it as it is heading
        (the path 1 m ahead within 60° of its heading), the post-processing left no corner of more
        than 60° that the car cannot round (a right-angle turn in a one-cell passage leads into a
        pocket it cannot leave without reversing), and it is at most 1.5× (+2 m) as long as what is
        left of the current path."""
        if self.last_sharp_turn > np.pi / 3:
            return False
        cum = arc_lengths(path)
        if cum[-1] > 1.5 * self.remaining + 2.0:
            return False
        ahead = np.array(point_at(path, cum, min(1.0, cum[-1]))) - state[:2]
        if np.hypot(*ahead) < 1e-6:
            return True
        turn = np.arctan2(ahead[1], ahead[0]) - state[2]
        return abs(wrap_angle(turn)) <= np.pi / 3

    def detour(self, state: np.ndarray, mask: np.ndarray | None) -> np.ndarray | None:
        """A path from the car with the ``mask`` cells blocked, if one exists and is an
        :meth:`acceptable_detour`; else ``None``."""
        new = None if mask is None else self.plan(state[:2], self.goal, extra_blocked=mask)
        return new if new is not None and self.acceptable_detour(state, new) else None

    def detour_within(self, state: np.ndarray, mask: np.ndarray | None) -> np.ndarray | None:
        """A path with the ``mask`` cells blocked, if one exists at most twice (+5 m) as long as what
        is left of the current one; else ``None``."""
        new = None if mask is None else self.plan(state[:2], self.goal, extra_blocked=mask)
        if new is None:
            return None
        length = float(np.hypot(*np.diff(new, axis=0).T).sum())
        if length > 2.0 * self.remaining + 5.0:
            return None
        return new
