"""Floyd-A*: A* followed by Floyd-style redundant-node removal (the paper's Floyd-A* baseline).

The smoothing used with A* in the path-planning literature the paper compares against: first
keep only the turning points (key nodes), then, from the start, connect each kept node straight
to the farthest later node it can see, dropping everything between. Both stages are the first two
of the project's post-processing (:func:`planners.smoothing.key_nodes`,
:func:`planners.smoothing.remove_redundant_nodes` with no clearance), so "can see" is the one
validity rule (:func:`planners.geometry.segment_is_free`) and the result passes ``validate_path``.
"""

from __future__ import annotations

import time

from planners.grid import GridMap
from planners.result import PlanResult
from planners.search.astar import astar
from planners.smoothing import key_nodes, remove_redundant_nodes


def floyd_astar(grid: GridMap, start: tuple[int, int], goal: tuple[int, int],
                heuristic: str = "octile") -> PlanResult:
    """A* (``heuristic`` as in :func:`~planners.search.astar.astar`) plus Floyd-style redundant-node
    removal. ``info["astar_length"]`` / ``info["astar_nodes"]`` describe the path before it."""
    t0 = time.perf_counter()
    res = astar(grid, start, goal, heuristic=heuristic)
    if not res.success:
        res.method = "floyd_astar"
        res.time_s = time.perf_counter() - t0
        return res
    path = remove_redundant_nodes(grid, key_nodes(res.path))
    dt = time.perf_counter() - t0
    info = {"astar_length": res.length, "astar_nodes": len(res.path)}
    return PlanResult(True, path, res.expanded, res.generated, dt, "ok", "floyd_astar", info)
