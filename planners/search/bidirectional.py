"""BA*: bidirectional A* (the paper's BA* baseline) with a provably correct termination rule.

A forward search from S and a backward search from G run on the 8-neighbourhood without corner
cutting (the same moves and validity rule as :func:`planners.search.astar.astar`; the graph is
undirected). Each side is A* with the *balanced* consistent heuristics of Ikeda et al. (1994)
and Goldberg & Harrelson (2005): with ``h_G``/``h_S`` the octile distances to G and to S,

    p_F(n) = (h_G(n) - h_S(n)) / 2,    p_B(n) = -p_F(n),

forward keys ``G_F(n) + p_F(n)`` and backward keys ``G_B(n) + p_B(n)``. Both potentials are
consistent (each edge's reduced cost is ≥ 0), so this is bidirectional Dijkstra on the reduced
graph, and its stopping rule carries over exactly:

    stop as soon as  top_F + top_B >= mu,

where ``mu`` is the cost of the best S–G path seen so far (the minimum over nodes labelled by
both sides of ``G_F(n) + G_B(n)``, updated whenever either side labels a node the other side has
labelled). At that point ``mu`` is optimal. (In the usual ``F = G + H`` form, with ``H_F = p_F +
D/2`` and ``D`` the octile distance S→G, the rule reads ``min F_F + min F_B >= mu + D``.) The side
with the smaller top key is expanded next. Ties are broken toward larger ``G`` as in A*, by the
same ``TIE_EPS`` folded into the key (optimal to a relative 1e-9).

If either open list runs empty, that side has closed its whole connected region: ``mu`` is then
optimal if finite, and there is no path if it is infinite.
"""

from __future__ import annotations

import time

import numpy as np
from numba import njit

from planners.grid import GridMap
from planners.result import PlanResult
from planners.search._heap import heap4_pop
from planners.search.astar import H_OCTILE, H_ZERO, heuristic, no_path_reason, trace_path
from planners.search.neighbourhoods import MOVES_8
from planners.search.open_list import open_root, push_open, relax
from planners.search.reachability import reachable, unreachable_reason
from planners.search.workspace import PAD, workspace

BA_HEURISTICS = {"octile": H_OCTILE, "zero": H_ZERO}


@njit(cache=True)
def _potential(hkind: int, x: int, y: int, sx: int, sy: int, tx: int, ty: int) -> float:
    """Forward potential ``p_F = (h_G - h_S) / 2`` (backward: ``-p_F``)."""
    return 0.5 * (heuristic(hkind, x, y, tx, ty) - heuristic(hkind, x, y, sx, sy))


@njit(cache=True)
def bidirectional_kernel(free, wp, off, mdx, mdy, cost, s, t, hkind,
                         g_f, par_f, st_f, gen_f, keys_f, nodes_f,
                         g_b, par_b, st_b, gen_b, keys_b, nodes_b):
    """Bidirectional A* between flat cells ``s`` and ``t`` over unit moves (the 8-neighbourhood's
    ``MoveTable``: offsets ``off``, components ``mdx``/``mdy``, costs ``cost``).

    Returns ``(mu, meet, expanded_f, expanded_b, generated)``; ``meet`` is -1 when there is no
    path. The forward tree (``par_f``) leads from ``meet`` back to ``s``, the backward tree
    (``par_b``) from ``meet`` to ``t``.
    """
    sx, sy = s % wp, s // wp
    tx, ty = t % wp, t // wp
    m = off.shape[0]
    rowoff = mdy * wp
    closed_f = gen_f + 1
    closed_b = gen_b + 1
    size_f, generated = open_root(g_f, par_f, st_f, gen_f, keys_f, nodes_f, s,
                                  _potential(hkind, sx, sy, sx, sy, tx, ty), 0)
    size_b, generated = open_root(g_b, par_b, st_b, gen_b, keys_b, nodes_b, t,
                                  -_potential(hkind, tx, ty, sx, sy, tx, ty), generated)
    if s == t:
        return 0.0, s, 0, 0, 1                      # one node, both trees' root
    expanded_f = 0
    expanded_b = 0
    mu = np.inf
    meet = -1
    while True:
        # drop stale tops so the keys compared below are those of open nodes
        while size_f > 0 and st_f[nodes_f[0]] == closed_f:
            _, size_f = heap4_pop(keys_f, nodes_f, size_f)
        while size_b > 0 and st_b[nodes_b[0]] == closed_b:
            _, size_b = heap4_pop(keys_b, nodes_b, size_b)
        if size_f == 0 or size_b == 0:
            break                                   # one side closed its whole region
        if keys_f[0] + keys_b[0] >= mu:
            break                                   # the stopping rule: mu is optimal
        forward = keys_f[0] <= keys_b[0]
        if forward:
            g_a, par_a, st_a, gen_a, size_a = g_f, par_f, st_f, gen_f, size_f
            keys_a, nodes_a = keys_f, nodes_f
            g_o, st_o, gen_o = g_b, st_b, gen_b
            sign = 1.0
            expanded_f += 1
        else:
            g_a, par_a, st_a, gen_a, size_a = g_b, par_b, st_b, gen_b, size_b
            keys_a, nodes_a = keys_b, nodes_b
            g_o, st_o, gen_o = g_f, st_f, gen_f
            sign = -1.0
            expanded_b += 1
        u, size_a = heap4_pop(keys_a, nodes_a, size_a)
        closed_a = gen_a + 1
        st_a[u] = closed_a
        ux = u % wp
        uy = u // wp
        gu = g_a[u]
        for k in range(m):
            v = u + off[k]
            # validity rule for unit moves: target and (diagonals) both orthogonal neighbours
            if free[v] == 0 or free[u + mdx[k]] == 0 or free[u + rowoff[k]] == 0:
                continue
            sv = st_a[v]
            if sv == closed_a:
                continue
            ng = gu + cost[k]
            if relax(g_a, par_a, st_a, gen_a, v, sv, ng, u):
                pv = sign * _potential(hkind, ux + mdx[k], uy + mdy[k], sx, sy, tx, ty)
                size_a, generated = push_open(keys_a, nodes_a, size_a, ng + pv, ng, v, generated)
                if st_o[v] >= gen_o and ng + g_o[v] < mu:     # labelled by the other side
                    mu = ng + g_o[v]
                    meet = v
        if forward:
            size_f = size_a
        else:
            size_b = size_a
    return mu, meet, expanded_f, expanded_b, generated


def bidirectional_astar(grid: GridMap, start: tuple[int, int], goal: tuple[int, int],
                        heuristic: str = "octile") -> PlanResult:
    """BA*: bidirectional A* on the 8-neighbourhood (no corner cutting), optimal like
    :func:`~planners.search.astar.astar`. ``heuristic="zero"`` gives bidirectional Dijkstra.

    ``info`` holds the meeting node, the optimal cost ``mu`` and each side's expansions.
    """
    if not isinstance(heuristic, str) or heuristic not in BA_HEURISTICS:
        raise ValueError(f"bidirectional_astar: unknown heuristic {heuristic!r}; "
                         f"choose one of {sorted(BA_HEURISTICS)}")
    t0 = time.perf_counter()
    if not reachable(grid, start, goal):
        return PlanResult.failure(unreachable_reason(start, goal), method="bidirectional_astar",
                                  time_s=time.perf_counter() - t0)
    ws = workspace(grid)
    fwd, bwd = ws.side(0), ws.side(1)
    mt = ws.moves(MOVES_8)
    s, t = ws.index(start), ws.index(goal)
    with ws.lock:
        gen_f, gen_b = fwd.next_gen(), bwd.next_gen()
        keys_f, nodes_f = fwd.heap(len(MOVES_8))
        keys_b, nodes_b = bwd.heap(len(MOVES_8))
        mu, meet, exp_f, exp_b, generated = bidirectional_kernel(
            ws.free, ws.wp, mt.off, mt.dx, mt.dy, mt.cost, s, t,
            BA_HEURISTICS[heuristic],
            fwd.g, fwd.parent, fwd.stamp, gen_f, keys_f, nodes_f,
            bwd.g, bwd.parent, bwd.stamp, gen_b, keys_b, nodes_b)
        if meet < 0:
            dt = time.perf_counter() - t0
            return PlanResult.failure(no_path_reason(start, goal), method="bidirectional_astar",
                                      expanded=exp_f + exp_b, generated=generated, time_s=dt)
        head = trace_path(fwd.parent, meet, ws.wp, PAD)          # start .. meet
        tail = trace_path(bwd.parent, meet, ws.wp, PAD)[::-1]    # meet .. goal
    path = np.concatenate([head, tail[1:]])
    dt = time.perf_counter() - t0
    meet_cell = (int(meet % ws.wp - PAD), int(meet // ws.wp - PAD))
    info = {"cost": float(mu), "meeting_node": meet_cell, "expanded_forward": exp_f,
            "expanded_backward": exp_b}
    return PlanResult(True, path, exp_f + exp_b, generated, dt, "ok", "bidirectional_astar", info)
