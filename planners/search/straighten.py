"""Validity-keeping straightening of a grid path: only its key nodes are kept (§2.1.2).

A 24-neighbourhood search follows a straight direction that is not one of its 24 moves by
alternating the two moves around it — (2, −1), (1, −1), (2, −1), … — and every alternation is a
direction change of the polyline. §2.1.2 asks the search to "skip meaningless intermediate nodes
and focus only on the key nodes". :func:`straighten` does that to the path the search returns, in
three passes; every segment it keeps or makes is accepted only if its centre-to-centre segment
touches no blocked cell (``segment_is_free``, the one validity rule):

1. **runs.** From an anchor, the chord is extended along the path by galloping (1, 2, 4, … nodes
   ahead while the chord is free, then a binary search between the last free and the first
   blocked chord), then the anchor moves to its end. This collapses every near-straight run of
   alternating moves in ``O(log run)`` line tests per kept node.
2. **corners.** On the nodes pass 1 kept, each anchor is joined to the farthest of the next
   ``horizon`` nodes it can see (Floyd-style redundant-node removal with a bounded look-ahead).
3. **pairs.** Where a node cannot be dropped, two consecutive key nodes b, c (between a and d)
   are replaced by one free cell X that sees a and d: a cell next to the point where the lines
   a→b and d→c meet, the corner the two turns approximate. Each such merge removes one turn and
   lengthens the path a little; merges are made cheapest first (in rounds of growing cost per
   merge) while the path stays at most ``slack`` longer than pass 2's result and no longer than
   the input.

Passes 1 and 2 keep a sub-sequence of the input's nodes (never longer, by the triangle
inequality); pass 3 moves a vertex to a free cell off the input. The result keeps the input's
route between obstacles (a free segment passes the obstacles on the same side), is valid wherever
the input is, and is never longer than the input.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from planners.geometry import segment_is_free
from planners.smoothing import greedy_line_of_sight

#: how many kept nodes ahead pass 2 looks for a visible one
DEFAULT_HORIZON = 12
#: how much longer than pass 2's result pass 3 may make the path to remove turns (a fraction;
#: chosen on tuning queries, see ``docs/bja_star.md``)
DEFAULT_SLACK = 0.01
#: pass 3's rounds: the most a single merge may add (cells) in each round, cheapest first
_MERGE_ROUNDS = (0.125, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0, np.inf)


@njit(cache=True, inline="always")
def _free(blocked: np.ndarray, path: np.ndarray, a: int, b: int) -> bool:
    return segment_is_free(blocked, path[a, 0], path[a, 1], path[b, 0], path[b, 1])


@njit(cache=True)
def _farthest_chord(blocked: np.ndarray, path: np.ndarray, a: int) -> int:
    """The end of the chord pass 1 keeps from anchor ``a``: galloping 1, 2, 4, … nodes ahead while
    the chord is free, then a binary search between the last free and the first blocked chord."""
    n = path.shape[0]
    good = a + 1                            # the path's own step is legal
    bad = n                                 # first index known not visible (n: none yet)
    step = 1
    while good < n - 1:
        c = min(good + step, n - 1)
        if not _free(blocked, path, a, c):
            bad = c
            break
        good = c
        step *= 2
    while bad - good > 1:
        mid = (good + bad) >> 1
        if _free(blocked, path, a, mid):
            good = mid
        else:
            bad = mid
    return good


@njit(cache=True)
def _runs(blocked: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Pass 1: indices kept by galloping chords (first and last always)."""
    kept = [0]
    while kept[-1] < path.shape[0] - 1:
        kept.append(_farthest_chord(blocked, path, kept[-1]))
    return np.array(kept, np.int64)


@njit(cache=True)
def straighten_indices(blocked: np.ndarray, path: np.ndarray, horizon: int) -> np.ndarray:
    """Indices of the nodes of ``path`` that :func:`straighten` keeps (first and last always)."""
    if path.shape[0] < 3:
        return np.arange(path.shape[0])
    first = _runs(blocked, path)
    if horizon < 2 or first.shape[0] < 3:
        return first
    # pass 2: the redundant-node removal of the post-processing, with no clearance
    return first[greedy_line_of_sight(blocked, blocked, path[first], 1.0, 0.0, horizon)]


@njit(cache=True)
def _polyline_length(v: np.ndarray, m: int) -> float:
    total = 0.0
    for q in range(m - 1):
        total += np.hypot(v[q + 1, 0] - v[q, 0], v[q + 1, 1] - v[q, 1])
    return total


@njit(cache=True)
def _merge_pairs(blocked: np.ndarray, v: np.ndarray, m: int, budget: float, cap: float) -> int:
    """One round of pass 3 on the first ``m`` vertices of ``v`` (changed in place): left to right,
    each pair b = v[i], c = v[i + 1] is replaced by the free cell X (of the 4 × 4 cells around the
    meeting point of the lines a→b and d→c ahead of a and of d) that sees a = v[i - 1] and
    d = v[i + 2] with the shortest a→X→d, if that adds at most ``cap`` and the path stays within
    ``budget``. Returns the new vertex count."""
    h, w = blocked.shape
    total = _polyline_length(v, m)
    i = 1
    while i + 2 < m:
        ax, ay, bx, by = v[i - 1, 0], v[i - 1, 1], v[i, 0], v[i, 1]
        cx, cy, dx, dy = v[i + 1, 0], v[i + 1, 1], v[i + 2, 0], v[i + 2, 1]
        rx, ry, sx, sy = bx - ax, by - ay, cx - dx, cy - dy
        den = rx * sy - ry * sx
        t = ((dx - ax) * sy - (dy - ay) * sx) / den if den != 0 else -1.0
        u = ((dx - ax) * ry - (dy - ay) * rx) / den if den != 0 else -1.0
        best = np.inf
        qx = qy = -1
        if t > 0.0 and u > 0.0:                     # the lines meet ahead of a and of d
            old = np.hypot(rx, ry) + np.hypot(cx - bx, cy - by) + np.hypot(sx, sy)
            fx = int(np.floor(ax + t * rx))
            fy = int(np.floor(ay + t * ry))
            for x in range(fx - 1, fx + 3):
                for y in range(fy - 1, fy + 3):
                    if x < 0 or y < 0 or x >= w or y >= h or blocked[y, x]:
                        continue
                    extra = np.hypot(x - ax, y - ay) + np.hypot(dx - x, dy - y) - old
                    if extra < best and extra <= cap and total + extra <= budget \
                            and segment_is_free(blocked, ax, ay, x, y) \
                            and segment_is_free(blocked, x, y, dx, dy):
                        best = extra
                        qx = x
                        qy = y
        if qx < 0:
            i += 1
            continue
        total += best                               # b, c -> X; try X with the next vertex
        v[i, 0] = qx
        v[i, 1] = qy
        v[i + 1:m - 1] = v[i + 2:m]
        m -= 1
    return m


def straighten(blocked: np.ndarray, path: np.ndarray, horizon: int = DEFAULT_HORIZON,
               slack: float = DEFAULT_SLACK) -> np.ndarray:
    """``path`` (``(N, 2)`` cells) reduced to its key nodes (module docstring); ``horizon`` = how
    many nodes ahead pass 2 looks (< 2: pass 1 only); ``slack`` = how much longer than pass 2's
    result pass 3 may make it (0: no pass 3)."""
    p = np.ascontiguousarray(path, dtype=np.int64)
    free = np.ascontiguousarray(blocked, dtype=np.bool_)
    v = p[straighten_indices(free, p, int(horizon))]
    if slack <= 0.0 or len(v) < 4:
        return v
    budget = min(_polyline_length(p, len(p)), (1.0 + slack) * _polyline_length(v, len(v)))
    m = len(v)
    for cap in _MERGE_ROUNDS:
        m = _merge_pairs(free, v, m, budget, cap)
    return v[:m].copy()
