"""The reference path: planned on the grid by ``planners.plan`` and tracked along its arc length.

The ego's progress is the arc length ``s`` of its projection onto the polyline; the projection is
searched only among segments within a window of arc length around the previous one, so a path
that doubles back past itself does not make the progress jump.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from planners.api import plan
from planners.geometry import project_onto_polyline
from planners.grid import GridMap

SMOOTHING = ("full", "corners", "none")


def plan_reference(grid: GridMap, start: tuple[int, int], goal: tuple[int, int], method: str,
                   inflation: float, max_curvature: float | None = None,
                   smooth: str = "full") -> np.ndarray | None:
    """World path ``(N, 2)`` (metres) from cell ``start`` to cell ``goal``, or ``None`` if there is none.

    The search runs on the grid inflated by ``inflation`` metres when start and goal are free there
    and it connects them, else on the raw grid (narrow passages stay usable). ``smooth``:

    * ``"full"`` — ``planners.smoothing.smooth_path``: key nodes, redundant nodes removed (line of
      sight keeping ``inflation`` metres of clearance), cubic Bézier corners (paper Eq. 14) within
      the car's curvature limit ``max_curvature``;
    * ``"corners"`` — only the Bézier corners, on the key nodes of the planner's path (the path
      keeps its course, e.g. its lane, and only its kinks are rounded);
    * ``"none"`` — the planner's cell centres.

    The result is a dense polyline from the start to the goal centre (metres).
    """
    candidates = []
    if inflation > 0:
        inflated = grid.inflated(inflation)
        if not inflated[start[1], start[0]] and not inflated[goal[1], goal[0]]:
            candidates.append(GridMap(inflated, grid.resolution, grid.name + "+inflated"))
    candidates.append(grid)
    for g in candidates:
        result = plan(g, start, goal, method=method)
        if result.success:
            if smooth == "none" or len(result.path) < 3:
                return result.world_path(grid.resolution)
            from planners.smoothing import key_nodes, smooth_corners, smooth_path

            if smooth == "full":
                dense = smooth_path(grid, result.path, clearance=inflation, max_curvature=max_curvature).path
            else:
                vertices = grid.cell_to_world(key_nodes(result.path))
                dense = smooth_corners(grid, vertices, inflation, max_curvature)[0]
            return drop_repeats(dense)
    return None


def drop_repeats(path: np.ndarray) -> np.ndarray:
    """The polyline without zero-length segments (consecutive repeated points)."""
    p = np.asarray(path, dtype=np.float64)
    keep = np.ones(len(p), dtype=bool)
    keep[1:] = np.any(np.diff(p, axis=0) != 0.0, axis=1)
    return np.ascontiguousarray(p[keep])


@njit(cache=True)
def project(path: np.ndarray, cum: np.ndarray, x: float, y: float, s_prev: float,
            window: float) -> tuple[float, float, float]:
    """Project ``(x, y)`` onto the polyline among the segments overlapping ``[s_prev − window,
    s_prev + window]`` (:func:`planners.geometry.project_onto_polyline`, in the env's floating-point
    order ``by_length``). Returns ``(s, signed lateral error, tangent heading)``; the lateral error is
    positive to the left of the path (``+y`` side of a path along ``+x``)."""
    if path.shape[0] == 1:
        return 0.0, 0.0, 0.0
    first = max(0, np.searchsorted(cum, s_prev - window) - 1)
    stop = np.searchsorted(cum, s_prev + window, side="right")
    _, s, lateral, heading, _, _ = project_onto_polyline(path, cum, x, y, first, stop, by_length=True)
    return s, lateral, heading
