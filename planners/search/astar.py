"""A* (Hart, Nilsson & Raphael 1968) on the 8-neighbourhood without corner cutting, and Dijkstra.

``F(n) = G(n) + H(n)`` (paper Eq. 1) with ``H`` the octile distance (admissible and consistent for
8-connected moves, so A* is optimal) or, as in the paper's experiments, the Manhattan distance
(Eq. 2; inadmissible on 8-connected grids, so it may return longer paths faster).

``dijkstra`` runs the same kernel with ``H = 0`` over any move set (8 or 24 neighbours); the test
suite uses it as the optimality oracle.

Speed (see ``benchmarks/planning.py``): the kernel runs on the padded flat grid of a
:class:`~planners.search.workspace.Workspace` (no bounds checks; precomputed move offsets), its
``g``/``parent`` buffers are reused across queries and reset lazily by a generation stamp, the
open and closed lists are those of ``open_list.py`` (a 4-ary heap on one key with ties broken
toward larger ``G``), and closed nodes are never reopened (optimal for a consistent heuristic). The
benchmark times it against the compiled C++ A* of ``pyastar2d``.
"""

from __future__ import annotations

import time

import numpy as np
from numba import njit

from planners.checks import number
from planners.grid import GridMap
from planners.result import PlanResult
from planners.search.neighbourhoods import MOVES_8, MOVES_24, SQRT2
from planners.search.open_list import close_best, open_root, push_open, relax
from planners.search.reachability import reachable, unreachable_reason
from planners.search.workspace import PAD, SearchSide, Workspace, workspace

H_ZERO, H_OCTILE, H_MANHATTAN, H_EUCLIDEAN = 0, 1, 2, 3
HEURISTICS = {"zero": H_ZERO, "octile": H_OCTILE, "manhattan": H_MANHATTAN,
              "euclidean": H_EUCLIDEAN}
_SQRT2_M1 = np.sqrt(2.0) - 1.0


@njit(cache=True)
def heuristic(kind: int, x: int, y: int, gx: int, gy: int) -> float:
    """``H(n)`` from ``(x, y)`` to ``(gx, gy)``: octile, Manhattan (Eq. 2), Euclidean (Eq. 3) or 0."""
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
def move_is_free(free: np.ndarray, u: int, ptr: np.ndarray, check: np.ndarray, k: int) -> bool:
    """The validity rule for move ``k`` from flat cell ``u``: every touched cell is free."""
    for j in range(ptr[k], ptr[k + 1]):
        if free[u + check[j]] == 0:
            return False
    return True


@njit(cache=True)
def astar_kernel(free, wp, off, mdx, mdy, cost, ptr, check, s, t, hkind, weight,
                 g, parent, stamp, gen, keys, nodes):
    """A* from flat cell ``s`` to ``t`` over the moves of a ``MoveTable``, key ``F = G + weight·H``
    (Eq. 1) with ties toward larger ``G``.

    Buffers ``g``/``parent``/``stamp`` follow the workspace's generation convention (``stamp ==
    gen`` open, ``gen + 1`` closed; see ``open_list``); the heap needs room for ``len(off) ×
    cells + 1`` entries (``SearchSide.heap``). Returns ``(found, expanded, generated)``.
    """
    closed = gen + 1
    tx, ty = t % wp, t // wp
    m = off.shape[0]
    size, generated = open_root(g, parent, stamp, gen, keys, nodes, s,
                                weight * heuristic(hkind, s % wp, s // wp, tx, ty), 0)
    u, expanded = -1, 0
    while size > 0 and u != t:
        u, size, expanded = close_best(keys, nodes, size, stamp, closed, expanded)
        if u < 0 or u == t:
            continue                                            # a stale entry, or the goal
        ux, uy, gu = u % wp, u // wp, g[u]
        for k in range(m):
            if not move_is_free(free, u, ptr, check, k):
                continue
            v = u + off[k]
            sv = stamp[v]
            if sv == closed:
                continue
            ng = gu + cost[k]
            if relax(g, parent, stamp, gen, v, sv, ng, u):
                hv = heuristic(hkind, ux + mdx[k], uy + mdy[k], tx, ty)
                size, generated = push_open(keys, nodes, size, ng + weight * hv, ng, v, generated)
    return u == t, expanded, generated


@njit(cache=True)
def astar8_kernel(free, wp, s, t, hkind, weight, g, parent, stamp, gen, keys, nodes):
    """:func:`astar_kernel` specialised to the 8-neighbourhood without corner cutting (a diagonal
    step needs both orthogonal neighbours free: the validity rule for unit moves)."""
    closed = gen + 1
    tx, ty = t % wp, t // wp
    size, generated = open_root(g, parent, stamp, gen, keys, nodes, s,
                                weight * heuristic(hkind, s % wp, s // wp, tx, ty), 0)
    off = np.array([1, -1, wp, -wp, wp + 1, wp - 1, -wp + 1, -wp - 1])
    mdx = np.array([1, -1, 0, 0, 1, -1, 1, -1])
    mdy = np.array([0, 0, 1, -1, 1, 1, -1, -1])
    u, expanded = -1, 0
    while size > 0 and u != t:
        u, size, expanded = close_best(keys, nodes, size, stamp, closed, expanded)
        if u < 0 or u == t:
            continue                                            # a stale entry, or the goal
        east, west, south, north = free[u + 1], free[u - 1], free[u + wp], free[u - wp]
        ux, uy, gu = u % wp, u // wp, g[u]
        for k in range(8):
            v = u + off[k]
            if free[v] == 0:
                continue
            if k == 4 and not (east and south):
                continue                                        # no corner cutting
            if k == 5 and not (west and south):
                continue
            if k == 6 and not (east and north):
                continue
            if k == 7 and not (west and north):
                continue
            ng = gu + (1.0 if k < 4 else SQRT2)
            sv = stamp[v]
            if sv != closed and relax(g, parent, stamp, gen, v, sv, ng, u):
                hv = heuristic(hkind, ux + mdx[k], uy + mdy[k], tx, ty)
                size, generated = push_open(keys, nodes, size, ng + weight * hv, ng, v, generated)
    return u == t, expanded, generated


@njit(cache=True)
def trace_path(parent: np.ndarray, t: int, wp: int, pad: int) -> np.ndarray:
    """Follow ``parent`` from flat cell ``t`` back to the root (parent -1): ``(N, 2)`` cells, root first."""
    count = 0
    v = t
    while v != -1:
        count += 1
        v = parent[v]
    path = np.empty((count, 2), np.int64)
    v = t
    for i in range(count - 1, -1, -1):
        path[i, 0] = v % wp - pad
        path[i, 1] = v // wp - pad
        v = parent[v]
    return path


def run_astar(ws: Workspace, side: SearchSide, start: tuple[int, int], goal: tuple[int, int],
              moves: np.ndarray, hkind: int, weight: float,
              record: list | None = None) -> tuple[np.ndarray, float, int, int]:
    """One A* query on a workspace: ``(path cells or empty, cost, expanded, generated)``.

    The octile and Manhattan heuristics are admissible only for the 8-neighbourhood; with
    ``MOVES_24`` use ``H_EUCLIDEAN`` or ``H_ZERO`` for optimal paths. A ``record`` list receives
    the ``(K, 2)`` cells the search closed (read under the workspace's lock).
    """
    s, t = ws.index(start), ws.index(goal)
    with ws.lock:
        gen = side.next_gen()
        keys, nodes = side.heap(len(moves))
        if moves is MOVES_8:
            found, expanded, generated = astar8_kernel(
                ws.free, ws.wp, s, t, hkind, weight, side.g, side.parent, side.stamp, gen, keys, nodes)
        else:
            mt = ws.moves(moves)
            found, expanded, generated = astar_kernel(
                ws.free, ws.wp, mt.off, mt.dx, mt.dy, mt.cost, mt.ptr, mt.check, s, t, hkind, weight,
                side.g, side.parent, side.stamp, gen, keys, nodes)
        if record is not None:
            record.append(ws.cells(np.flatnonzero(side.stamp == gen + 1)))
        if not found:
            return np.empty((0, 2), np.int64), float("inf"), expanded, generated
        return trace_path(side.parent, t, ws.wp, PAD), float(side.g[t]), expanded, generated


def no_path_reason(start: tuple[int, int], goal: tuple[int, int]) -> str:
    return (f"no path from {tuple(start)} to {tuple(goal)}: the goal is not reachable "
            "(the search exhausted the start's connected region)")


def _run(grid: GridMap, start, goal, moves, hkind: int, weight: float, method: str,
         record_expanded: bool = False) -> PlanResult:
    t0 = time.perf_counter()
    if not reachable(grid, start, goal):
        return PlanResult.failure(unreachable_reason(start, goal), method=method,
                                  time_s=time.perf_counter() - t0)
    ws = workspace(grid)
    record: list | None = [] if record_expanded else None
    path, cost, expanded, generated = run_astar(ws, ws.side(0), start, goal, moves, hkind, weight, record)
    dt = time.perf_counter() - t0
    info = {"expanded_forward": record[0]} if record else {}
    if len(path) == 0:
        return PlanResult.failure(no_path_reason(start, goal), method=method, expanded=expanded,
                                  generated=generated, time_s=dt, info=info)
    return PlanResult(True, path, expanded, generated, dt, "ok", method, {"cost": cost, **info})


def astar(grid: GridMap, start: tuple[int, int], goal: tuple[int, int],
          heuristic: str = "octile", weight: float = 1.0, record_expanded: bool = False) -> PlanResult:
    """A*, 8-neighbourhood, no corner cutting. ``heuristic``: ``"octile"`` (default, optimal),
    ``"manhattan"`` (the paper's setting), ``"euclidean"``; ``weight`` > 1 gives weighted A*;
    ``record_expanded``: ``info["expanded_forward"]`` holds the cells the search closed."""
    if not isinstance(heuristic, str) or heuristic not in HEURISTICS:
        raise ValueError(f"astar: unknown heuristic {heuristic!r}; choose one of {sorted(HEURISTICS)}")
    weight = number("astar: option weight", weight, lo=0.0)
    return _run(grid, start, goal, MOVES_8, HEURISTICS[heuristic], weight, "astar",
                bool(record_expanded))


def dijkstra(grid: GridMap, start: tuple[int, int], goal: tuple[int, int],
             neighbourhood: int = 8) -> PlanResult:
    """Dijkstra over the 8- or 24-neighbourhood (every move checked with the validity rule, no
    open-area restriction on the outer 16 moves): the optimality oracle."""
    if isinstance(neighbourhood, (bool, np.bool_)) or neighbourhood not in (8, 24):
        raise ValueError(f"dijkstra: neighbourhood must be 8 or 24, got {neighbourhood}")
    moves = MOVES_8 if neighbourhood == 8 else MOVES_24
    return _run(grid, start, goal, moves, H_ZERO, 0.0, "dijkstra")
