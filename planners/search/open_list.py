"""The open and closed lists of the compiled best-first searches (A*, the 8-neighbour A*, Theta*,
BA*), as small helpers that each kernel calls in its expansion loop: the per-expansion and
per-successor ones (``close_best``, ``relax``, ``push_open``) are inlined (``inline="always"``: numba
splices them in at IR level, so the loop compiles as if written out); ``open_root``, once per
search, is a plain call.

The lists live in the workspace's per-side buffers (:class:`~planners.search.workspace.SearchSide`):
``g`` (``G(n)``, the cost from the root), ``parent`` (the search tree) and ``stamp``, a generation
stamp per node — ``stamp == gen`` is on the open list, ``stamp == gen + 1`` on the closed list,
anything else unlabelled in this search. The open list is a plain 4-ary heap (``_heap.py``) with
lazy deletion: relaxing an open node pushes it again, and the stale entry is skipped when it
surfaces. Its key is ``F - TIE_EPS·G``: ``F`` with ties broken toward larger ``G``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from planners.search._heap import heap4_push, pop

#: tie-breaking toward larger G folded into the key: ``key = F - TIE_EPS·G``. Popping by this key
#: instead of ``F`` can cost at most a relative ``TIE_EPS`` of optimality: the returned cost is
#: at most ``C* / (1 - TIE_EPS)`` (a popped node ``u`` has ``F(u) - eps·G(u) <= F(n) - eps·G(n)``
#: for the open node ``n`` on an optimal path, so ``F(u) <= C* + eps·G(u)``).
TIE_EPS = 2.0**-30


@njit(cache=True)
def open_root(g: np.ndarray, parent: np.ndarray, stamp: np.ndarray, gen: int, keys: np.ndarray,
              nodes: np.ndarray, root: int, key: float, generated: int) -> tuple:
    """Label the root (``G = 0``, no parent), put it on the empty open list with ``key`` and count
    it generated: ``(size 1, generated + 1)``.

    A call, not inlined: it runs once per search, and inlined its array arguments would become
    aliases that keep the caller's loop from being optimised as well."""
    g[root] = 0.0
    parent[root] = -1
    stamp[root] = gen
    return heap4_push(keys, nodes, 0, key, root), generated + 1


@njit(cache=True, inline="always")
def push_open(keys: np.ndarray, nodes: np.ndarray, size: int, f: float, g: float, node: int,
              generated: int) -> tuple:
    """Put ``node`` on the open list by ``F = f`` with ties toward larger ``G = g`` and count the
    generated node: ``(size, generated + 1)``."""
    return heap4_push(keys, nodes, size, f - TIE_EPS * g, node), generated + 1


@njit(cache=True, inline="always")
def close_best(keys: np.ndarray, nodes: np.ndarray, size: int, stamp: np.ndarray, closed: int,
               expanded: int) -> tuple:
    """Pop the open list's best entry and move its node to the closed list, counting the
    expansion: ``(node, size, expanded + 1)``; ``(-1, size, expanded)`` when the entry is stale (its
    node already closed: lazy deletion). The open list must not be empty.

    The caller loops (inlined, a loop over the array arguments here would leave reference-count
    updates in its expansion loop); the heap's pop is inlined too (a call to ``heap4_pop`` from
    an inlined helper costs more than the pop)."""
    u, size = pop(keys, nodes, None, 0, size)
    if stamp[u] == closed:
        return -1, size, expanded
    stamp[u] = closed
    return u, size, expanded + 1


@njit(cache=True, inline="always")
def relax(g: np.ndarray, parent: np.ndarray, stamp: np.ndarray, gen: int, v: int, sv: int,
          ng: float, via: int) -> bool:
    """Relax an edge into ``v`` (stamp ``sv``, not on the closed list) with tentative cost ``ng``
    through ``via``: when ``v`` is not open yet or ``ng`` improves its ``G``, set ``G(v) = ng``,
    ``parent(v) = via``, mark it open and return True (the caller then pushes it)."""
    if sv != gen or ng < g[v]:
        g[v] = ng
        parent[v] = via
        stamp[v] = gen
        return True
    return False
