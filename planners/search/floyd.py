"""Floyd-A*: A* followed by Floyd-style redundant-node removal (the paper's Floyd-A* baseline).

The smoothing used with A* in the path-planning literature the paper compares against: first
drop the collinear intermediate nodes (keep the turning points), then, from the start, connect
each kept node straight to the farthest later node it can see, dropping everything between.
"Can see" is the one validity rule (:func:`planners.geometry.segment_is_free`: every cell the
centre-to-centre segment touches is free), so the result passes ``validate_path``. The A* steps
themselves always satisfy it, so a node can always reach its successor.
"""

from __future__ import annotations

import time

import numpy as np
from numba import njit

from planners.geometry import segment_is_free
from planners.grid import GridMap
from planners.result import PlanResult
from planners.search.astar import astar


def turning_points(path: np.ndarray) -> np.ndarray:
    """Start, goal and every node of a cell path where the step direction changes."""
    p = np.asarray(path, dtype=np.int64)
    if len(p) < 3:
        return p.copy()
    d = np.diff(p, axis=0)
    cross = d[:-1, 0] * d[1:, 1] - d[:-1, 1] * d[1:, 0]
    dot = d[:-1, 0] * d[1:, 0] + d[:-1, 1] * d[1:, 1]
    keep = np.concatenate([[True], (cross != 0) | (dot <= 0), [True]])
    return p[keep]


@njit(cache=True)
def _farthest_visible(blocked: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    n = nodes.shape[0]
    keep = np.empty(n, np.int64)
    keep[0] = 0
    count = 1
    i = 0
    while i < n - 1:
        nxt = i + 1
        for j in range(n - 1, i + 1, -1):
            if segment_is_free(blocked, nodes[i, 0], nodes[i, 1], nodes[j, 0], nodes[j, 1]):
                nxt = j
                break
        keep[count] = nxt
        count += 1
        i = nxt
    return keep[:count]


def remove_redundant_nodes(blocked: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Floyd-style smoothing of a valid cell path: turning points, then greedy farthest line of
    sight. Returns the kept nodes ``(M, 2)``, start first and goal last."""
    nodes = np.ascontiguousarray(turning_points(path))
    if len(nodes) < 3:
        return nodes
    return nodes[_farthest_visible(np.asarray(blocked, dtype=np.bool_), nodes)]


def floyd_astar(grid: GridMap, start: tuple[int, int], goal: tuple[int, int],
                heuristic: str = "octile") -> PlanResult:
    """A* (``heuristic`` as in :func:`~planners.search.astar.astar`) plus Floyd-style redundant-node
    removal. ``info["astar_length"]`` is the length before smoothing."""
    t0 = time.perf_counter()
    res = astar(grid, start, goal, heuristic=heuristic)
    if not res.success:
        res.method = "floyd_astar"
        res.time_s = time.perf_counter() - t0
        return res
    path = remove_redundant_nodes(grid.blocked, res.path)
    dt = time.perf_counter() - t0
    info = {"astar_length": res.length, "astar_nodes": len(res.path)}
    return PlanResult(True, path, res.expanded, res.generated, dt, "ok", "floyd_astar", info)
