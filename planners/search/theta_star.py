"""Theta* (Nash, Daniel, Koenig & Felner 2007): any-angle A*, the path-quality reference.

A* on the 8-neighbourhood (no corner cutting) with the Euclidean heuristic (Eq. 3), except that
when a node ``u`` generates a neighbour ``v`` and ``u``'s parent sees ``v``, ``v`` is linked to
that parent directly (cost: the straight-line distance) instead of to ``u`` — so paths bend only
at obstacle corners. Line of sight is the one validity rule (``planners.geometry.segment_is_free``),
so every returned segment passes ``validate_path``. Not guaranteed optimal among any-angle paths.
"""

from __future__ import annotations

import time

import numpy as np
from numba import njit

from planners.geometry import segment_is_free
from planners.grid import GridMap
from planners.result import PlanResult
from planners.search.astar import move_is_free, no_path_reason, trace_path
from planners.search.neighbourhoods import MOVES_8
from planners.search.open_list import close_best, open_root, push_open, relax
from planners.search.reachability import reachable, unreachable_reason
from planners.search.workspace import PAD, workspace


@njit(cache=True)
def theta_star_kernel(blocked, free, wp, off, cost, ptr, check, s, t, g, parent, stamp, gen,
                      keys, nodes):
    """Theta* from flat cell ``s`` to ``t``; returns ``(found, expanded, generated)``."""
    closed = gen + 1
    tx, ty = t % wp, t // wp
    m = off.shape[0]
    size, generated = open_root(g, parent, stamp, gen, keys, nodes, s, 0.0, 0)
    u, expanded = -1, 0
    while size > 0 and u != t:
        u, size, expanded = close_best(keys, nodes, size, stamp, closed, expanded)
        if u < 0 or u == t:
            continue                                            # a stale entry, or the goal
        p = parent[u]
        px, py, gu = p % wp, p // wp, g[u]
        for k in range(m):
            v = u + off[k]
            if not move_is_free(free, u, ptr, check, k) or stamp[v] == closed:
                continue
            vx, vy = v % wp, v // wp
            if p >= 0 and segment_is_free(blocked, px - PAD, py - PAD, vx - PAD, vy - PAD):
                ng = g[p] + np.sqrt((vx - px) ** 2 + (vy - py) ** 2)     # path 2: parent's view
                par = p
            else:
                ng = gu + cost[k]
                par = u
            if relax(g, parent, stamp, gen, v, stamp[v], ng, par):
                hv = np.sqrt((vx - tx) ** 2 + (vy - ty) ** 2)              # Eq. 3
                size, generated = push_open(keys, nodes, size, ng + hv, ng, v, generated)
    return u == t, expanded, generated


def theta_star(grid: GridMap, start: tuple[int, int], goal: tuple[int, int]) -> PlanResult:
    """Theta*: an any-angle path (its vertices as cells) from ``start`` to ``goal``."""
    t0 = time.perf_counter()
    if not reachable(grid, start, goal):
        return PlanResult.failure(unreachable_reason(start, goal), method="theta_star",
                                  time_s=time.perf_counter() - t0)
    ws = workspace(grid)
    side = ws.side(0)
    mt = ws.moves(MOVES_8)
    s, t = ws.index(start), ws.index(goal)
    with ws.lock:
        keys, nodes = side.heap(len(MOVES_8))
        found, expanded, generated = theta_star_kernel(
            grid.blocked, ws.free, ws.wp, mt.off, mt.cost, mt.ptr, mt.check, s, t,
            side.g, side.parent, side.stamp, side.next_gen(), keys, nodes)
        if not found:
            return PlanResult.failure(no_path_reason(start, goal), method="theta_star",
                                      expanded=expanded, generated=generated,
                                      time_s=time.perf_counter() - t0)
        path = trace_path(side.parent, t, ws.wp, PAD)
        cost = float(side.g[t])
    dt = time.perf_counter() - t0
    return PlanResult(True, path, expanded, generated, dt, "ok", "theta_star", {"cost": cost})
