"""The meeting node M of the bidirectional search (paper §2.1.3, Fig. 4).

M is the free cell nearest the midpoint of the straight line S→G:

* Fig. 4a — the midpoint lies in a free cell: that cell is M.
* Fig. 4b(i) — it lies on an obstacle: a circle of radius ``m`` (the step, default 10 cells) around
  the midpoint is searched for free cells.
* Fig. 4b(ii) — no free cell within it: the circle grows by ``m`` again, and again, until one holds a
  free cell.

A step of ``m`` usually overshoots: the circle that first holds free cells can be up to ``m`` cells
larger than needed. The step is then halved (m/2, m/4, …, 1 cell) to shrink the circle back to the
smallest radius (to within one cell) that still holds a free cell, so M really is (one of) the
free cells nearest the midpoint. Among the free cells of that last circle, the paper picks the one
with the smallest "substitution value estimated with the Manhattan distance"; we read it as the
Manhattan estimate of a path through the cell, ``|S−L|₁ + |L−G|₁`` (Eq. 2), ties broken by the
Euclidean distance to the midpoint and then by cell index.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit


class MeetingNode(NamedTuple):
    """The chosen meeting node and how it was found (for plots and tests; a named tuple because
    every bidirectional query builds one).

    ``midpoint`` is the midpoint of S→G in cell coordinates (cell centres at integers);
    ``radius`` the radius of the last circle searched (0 when the midpoint's cell is free);
    ``radii`` every circle radius tried, in order; ``candidates`` the free cells of the last circle.
    """

    cell: tuple[int, int]
    midpoint: tuple[float, float]
    radius: float
    radii: list[float]
    candidates: np.ndarray


@njit(cache=True)
def _free_within(blocked: np.ndarray, mx: float, my: float, r: float) -> np.ndarray:
    """Free cells (x, y) whose centre is within distance ``r`` of (mx, my), row by row."""
    h, w = blocked.shape
    x0, x1 = max(0, int(math.floor(mx - r))), min(w - 1, int(math.ceil(mx + r)))
    y0, y1 = max(0, int(math.floor(my - r))), min(h - 1, int(math.ceil(my + r)))
    out = np.empty((max(0, x1 - x0 + 1) * max(0, y1 - y0 + 1), 2), np.int64)
    n = 0
    r2 = r * r + 1e-9
    for y in range(y0, y1 + 1):
        for x in range(x0, x1 + 1):
            if not blocked[y, x] and (x - mx) ** 2 + (y - my) ** 2 <= r2:
                out[n, 0] = x
                out[n, 1] = y
                n += 1
    return out[:n]


def find_meeting_node(blocked: np.ndarray, start: tuple[int, int], goal: tuple[int, int],
                      step: int = 10) -> MeetingNode:
    """The meeting node for S→G on ``blocked`` (``[y, x]``, True = blocked), searched in steps of
    ``step`` cells as in Fig. 4. The grid must hold at least one free cell (S is free)."""
    if isinstance(step, bool) or not isinstance(step, (int, np.integer)) or step < 1:
        raise ValueError(f"meeting_step must be an integer >= 1 (cells), got {step!r}")
    sx, sy = start
    gx, gy = goal
    mx, my = 0.5 * (sx + gx), 0.5 * (sy + gy)
    h, w = blocked.shape
    # Fig. 4a: the cell(s) containing the midpoint (two or four when it lies on a cell border).
    xs = range(math.floor(mx), math.ceil(mx) + 1)
    ys = range(math.floor(my), math.ceil(my) + 1)
    free = [(x, y) for y in ys for x in xs if not blocked.item(y, x)]
    if free:
        # (the common case, in plain Python: the same order as the lexsort below)
        best = min(free, key=lambda c: (abs(c[0] - sx) + abs(c[1] - sy) + abs(c[0] - gx) + abs(c[1] - gy),
                                        math.hypot(c[0] - mx, c[1] - my), c[1], c[0]))
        return MeetingNode((int(best[0]), int(best[1])), (mx, my), 0.0, [0.0], np.array(free, np.int64))
    radii: list[float] = [0.0]
    # Fig. 4b(i)/(ii): circles of radius m, 2m, ... until one holds a free cell.
    lo, hi = 0.0, float(step)
    far = math.hypot(max(mx, w - 1 - mx), max(my, h - 1 - my))
    radii.append(hi)
    cand = _free_within(blocked, mx, my, hi)
    while len(cand) == 0:
        if hi > far:
            raise ValueError("the grid has no free cell")  # unreachable: S is free
        lo, hi = hi, hi + step
        radii.append(hi)
        cand = _free_within(blocked, mx, my, hi)
    # The last step overshot by up to m: halve it (m/2, m/4, ...) until the circle is tight to
    # one cell. Invariant: no free cell within lo, ``cand`` = the free cells within hi, hi - lo == s.
    s = float(step)
    while hi - lo > 1.0:
        s /= 2.0
        r = lo + s
        radii.append(r)
        inner = _free_within(blocked, mx, my, r)
        if len(inner) > 0:
            hi, cand = r, inner
        else:
            lo = r
    radius = hi
    # the smallest Manhattan "substitution value" |S−L|₁ + |L−G|₁ (Eq. 2), then nearest the midpoint
    subst = (np.abs(cand[:, 0] - sx) + np.abs(cand[:, 1] - sy)
             + np.abs(cand[:, 0] - gx) + np.abs(cand[:, 1] - gy))
    near = np.hypot(cand[:, 0] - mx, cand[:, 1] - my)
    k = int(np.lexsort((cand[:, 0], cand[:, 1], near, subst))[0])
    return MeetingNode((int(cand[k, 0]), int(cand[k, 1])), (mx, my), float(radius), radii, cand)
