"""A* (Hart, Nilsson & Raphael 1968) on the 8-neighbourhood without corner cutting, and Dijkstra.

``F(n) = G(n) + H(n)`` (paper Eq. 1) with ``H`` the octile distance (admissible and consistent for
8-connected moves, so A* is optimal) or, as in the paper's experiments, the Manhattan distance
(Eq. 2; inadmissible on 8-connected grids, so it may return longer paths faster).

``dijkstra`` runs the same kernel with ``H = 0`` over any move set (8 or 24 neighbours); the test
suite uses it as the optimality oracle.
"""

from __future__ import annotations

import time

import numpy as np
from numba import njit

from planners.geometry import segment_is_free
from planners.grid import GridMap
from planners.result import PlanResult
from planners.search._heap import heap_new, heap_pop, heap_push
from planners.search.neighbourhoods import MOVES_8, MOVES_24, move_costs

H_ZERO, H_OCTILE, H_MANHATTAN, H_EUCLIDEAN = 0, 1, 2, 3
HEURISTICS = {"zero": H_ZERO, "octile": H_OCTILE, "manhattan": H_MANHATTAN,
              "euclidean": H_EUCLIDEAN}
_SQRT2_M1 = np.sqrt(2.0) - 1.0


@njit(cache=True)
def heuristic(kind: int, x: int, y: int, gx: int, gy: int) -> float:
    dx = abs(x - gx)
    dy = abs(y - gy)
    if kind == H_OCTILE:
        return max(dx, dy) + _SQRT2_M1 * min(dx, dy)
    if kind == H_MANHATTAN:
        return float(dx + dy)                                   # Eq. 2
    if kind == H_EUCLIDEAN:
        return np.sqrt(dx * dx + dy * dy)                       # Eq. 3
    return 0.0


@njit(cache=True)
def _search(blocked: np.ndarray, sx: int, sy: int, gx: int, gy: int, moves: np.ndarray,
            costs: np.ndarray, hkind: int, weight: float):
    h, w = blocked.shape
    n = h * w
    g = np.full(n, np.inf)
    parent = np.full(n, -1, np.int64)
    closed = np.zeros(n, np.bool_)
    cap = n * moves.shape[0] + 1
    keys, ties, nodes = heap_new(min(cap, 8 * n + 16))
    size = 0
    s = sy * w + sx
    goal = gy * w + gx
    g[s] = 0.0
    size = heap_push(keys, ties, nodes, size, weight * heuristic(hkind, sx, sy, gx, gy), 0.0, s)
    expanded = 0
    generated = 1
    eight = moves.shape[0] == 8
    while size > 0:
        _, u, size = heap_pop(keys, ties, nodes, size)
        if closed[u]:
            continue
        closed[u] = True
        expanded += 1
        if u == goal:
            break
        ux = u % w
        uy = u // w
        for k in range(moves.shape[0]):
            vx = ux + moves[k, 0]
            vy = uy + moves[k, 1]
            if vx < 0 or vy < 0 or vx >= w or vy >= h:
                continue
            if blocked[vy, vx]:
                continue
            if eight:
                if moves[k, 0] != 0 and moves[k, 1] != 0:
                    if blocked[uy, vx] or blocked[vy, ux]:
                        continue
            elif not segment_is_free(blocked, ux, uy, vx, vy):
                continue
            v = vy * w + vx
            if closed[v]:
                continue
            ng = g[u] + costs[k]
            if ng < g[v]:
                g[v] = ng
                parent[v] = u
                hv = heuristic(hkind, vx, vy, gx, gy)
                if size >= keys.shape[0]:
                    # grow the heap (rare: lazy deletion leaves stale entries)
                    k2 = np.empty(2 * keys.shape[0], np.float64)
                    t2 = np.empty(2 * keys.shape[0], np.float64)
                    n2 = np.empty(2 * keys.shape[0], np.int64)
                    k2[:size] = keys[:size]
                    t2[:size] = ties[:size]
                    n2[:size] = nodes[:size]
                    keys, ties, nodes = k2, t2, n2
                size = heap_push(keys, ties, nodes, size, ng + weight * hv, hv, v)
                generated += 1
    if not closed[goal]:
        return np.empty((0, 2), np.int64), np.inf, expanded, generated
    count = 1
    v = goal
    while v != s:
        v = parent[v]
        count += 1
    path = np.empty((count, 2), np.int64)
    v = goal
    for i in range(count - 1, -1, -1):
        path[i, 0] = v % w
        path[i, 1] = v // w
        v = parent[v]
    return path, g[goal], expanded, generated


def _run(grid: GridMap, start, goal, moves, hkind: int, weight: float, method: str) -> PlanResult:
    costs = move_costs(moves)
    t0 = time.perf_counter()
    path, cost, expanded, generated = _search(
        grid.blocked, start[0], start[1], goal[0], goal[1], moves, costs, hkind, weight)
    dt = time.perf_counter() - t0
    if len(path) == 0:
        return PlanResult.failure(
            f"no path from {tuple(start)} to {tuple(goal)}: the goal is not reachable",
            method=method, expanded=expanded, generated=generated, time_s=dt)
    return PlanResult(True, path, expanded, generated, dt, "ok", method, {"cost": float(cost)})


def astar(grid: GridMap, start: tuple[int, int], goal: tuple[int, int],
          heuristic: str = "octile", weight: float = 1.0) -> PlanResult:
    """A*, 8-neighbourhood, no corner cutting. ``heuristic``: ``"octile"`` (default, optimal),
    ``"manhattan"`` (the paper's setting), ``"euclidean"``; ``weight`` > 1 gives weighted A*."""
    if heuristic not in HEURISTICS:
        raise ValueError(f"astar: unknown heuristic {heuristic!r}; choose one of {sorted(HEURISTICS)}")
    if not weight >= 0:
        raise ValueError(f"astar: weight must be >= 0, got {weight}")
    return _run(grid, start, goal, MOVES_8, HEURISTICS[heuristic], float(weight), "astar")


def dijkstra(grid: GridMap, start: tuple[int, int], goal: tuple[int, int],
             neighbourhood: int = 8) -> PlanResult:
    """Dijkstra over the 8- or 24-neighbourhood (every move checked with the validity rule, no
    open-area restriction on the outer 16 moves): the optimality oracle."""
    if neighbourhood not in (8, 24):
        raise ValueError(f"dijkstra: neighbourhood must be 8 or 24, got {neighbourhood}")
    moves = MOVES_8 if neighbourhood == 8 else MOVES_24
    return _run(grid, start, goal, moves, H_ZERO, 0.0, "dijkstra")
