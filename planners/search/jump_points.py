"""Jump-point selection on the straight line S→G (paper §2.1.2, Fig. 3).

These are not Harabor's JPS jump points: they are way-points on the segment joining the start S
and the goal G. The line is rasterised with the exact supercover (every cell it touches), the runs
of blocked cells on it are found, and for each run the nearest free cell before and after it on the
line. The paper's three distances follow:

* ``d1`` — between the two free cells flanking a blocked run (how thick the obstacle is on the line);
* ``d2`` — from S to the first free cell in front of the first run;
* ``d3`` — from the last free cell behind the last run to G.

Between the runs the line is free. A free stretch whose end cells are at least ``threshold`` cells
apart (counting both ends, so ``threshold = 3`` means a centre-to-centre span of at least 2 cells:
the paper's "maximum distance between two grid centres is 14, minimum between three is 20") is an
*open area* and gets a jump point at its midpoint; shorter (dense) stretches get none. The jump
points split S→G into the piecewise intervals (S, J1, …, Jk, G) of the piecewise heuristic (§2.1.4).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from planners.geometry import _supercover, segment_is_free, supercover


class JumpPointSelection(NamedTuple):
    """Everything §2.1.2 computes, kept so it can be plotted and tested (all numpy arrays; a named
    tuple because a query builds one: a frozen dataclass cost a few microseconds more).

    ``line`` holds the supercover cells of S→G ordered from S to G; ``runs`` the ``(first, last)``
    index pairs (into ``line``) of each blocked run; ``flanks`` the free cells before/after each run
    ``(r, 2, 2)``; ``d1`` one distance per run; ``d2``/``d3`` as in the paper (``nan`` when the line
    is free); ``stretches`` the ``(first, last)`` index pairs of the free stretches between the runs,
    ``spans`` how many cells each spans and ``open`` whether it is an open area; ``jump_points`` a
    ``(k, 2)`` int array ordered from S to G.
    """

    line: np.ndarray
    runs: np.ndarray
    flanks: np.ndarray
    d1: np.ndarray
    d2: float
    d3: float
    stretches: np.ndarray
    spans: np.ndarray
    open: np.ndarray
    jump_points: np.ndarray


@njit(cache=True)
def _line_cells(sx: int, sy: int, gx: int, gy: int) -> np.ndarray:
    cells = _supercover(sx, sy, gx, gy)              # ordered by column, then row
    dx = gx - sx
    dy = gy - sy
    scale = 8 * (dx * dx + dy * dy) + 1               # > any squared distance to S on the line
    key = np.empty(cells.shape[0], np.int64)
    for i in range(cells.shape[0]):
        rx = cells[i, 0] - sx
        ry = cells[i, 1] - sy
        # (projection on S→G, squared distance to S) packed into one exact integer key
        key[i] = (rx * dx + ry * dy) * scale + rx * rx + ry * ry
    return cells[np.argsort(key, kind="mergesort")]   # stable: exact ties keep column order


def line_cells(start: tuple[int, int], goal: tuple[int, int]) -> np.ndarray:
    """Supercover cells of the centre-to-centre segment S→G, ordered from S to G.

    Cells are sorted by the projection of their centre on S→G (ties — the two cells touched at a
    lattice corner — by their distance to S, then by column, so the order is deterministic).
    """
    sx, sy, gx, gy = int(start[0]), int(start[1]), int(goal[0]), int(goal[1])
    if max(abs(gx - sx), abs(gy - sy)) > 20_000:      # the packed key would overflow int64
        cells = supercover(start, goal)
        rel = cells - np.array([sx, sy])
        d = np.array([gx - sx, gy - sy])
        return cells[np.lexsort((cells[:, 0], (rel ** 2).sum(axis=1), rel @ d))]
    return _line_cells(sx, sy, gx, gy)


@njit(cache=True)
def _scan(blocked: np.ndarray, line: np.ndarray, threshold: float):
    """One pass along the line: blocked runs and free stretches (index pairs into ``line``), each
    stretch's span in cells (counting both end cells), whether it is open (span >= threshold), and
    for each open stretch the index of its free cell nearest the midpoint of its end centres."""
    n = line.shape[0]
    runs = np.empty((n, 2), np.int64)
    free = np.empty((n, 2), np.int64)
    nr = 0
    nf = 0
    i = 0
    while i < n:
        j = i
        occ = blocked[line[i, 1], line[i, 0]]
        while j + 1 < n and blocked[line[j + 1, 1], line[j + 1, 0]] == occ:
            j += 1
        if occ:
            runs[nr, 0] = i
            runs[nr, 1] = j
            nr += 1
        else:
            free[nf, 0] = i
            free[nf, 1] = j
            nf += 1
        i = j + 1
    spans = np.empty(nf, np.float64)
    is_open = np.zeros(nf, np.bool_)
    jump_idx = np.empty(nf, np.int64)
    nj = 0
    for k in range(nf):
        a = free[k, 0]
        b = free[k, 1]
        ex = float(line[b, 0] - line[a, 0])
        ey = float(line[b, 1] - line[a, 1])
        spans[k] = np.sqrt(ex * ex + ey * ey) + 1.0
        if spans[k] >= threshold - 1e-9:
            is_open[k] = True
            mx = 0.5 * (line[a, 0] + line[b, 0])
            my = 0.5 * (line[a, 1] + line[b, 1])
            best = a
            bd = np.inf
            for c in range(a, b + 1):
                d = (line[c, 0] - mx) ** 2 + (line[c, 1] - my) ** 2
                if d < bd:
                    bd = d
                    best = c
            jump_idx[nj] = best
            nj += 1
    return runs[:nr].copy(), free[:nf].copy(), spans, is_open, jump_idx[:nj].copy()


@njit(cache=True)
def _select(blocked: np.ndarray, line: np.ndarray, threshold: float):
    """Everything of :class:`JumpPointSelection` but the line, in one compiled pass (a query pays
    one call instead of a dozen small numpy operations)."""
    runs, stretches, spans, is_open, jump_idx = _scan(blocked, line, threshold)
    r = runs.shape[0]
    flanks = np.empty((r, 2, 2), np.int64)
    d1 = np.empty(r, np.float64)
    for i in range(r):
        for c in range(2):
            flanks[i, 0, c] = line[runs[i, 0] - 1, c]      # the free cell in front of the run
            flanks[i, 1, c] = line[runs[i, 1] + 1, c]      # ... and behind it
        d1[i] = np.hypot(flanks[i, 1, 0] - flanks[i, 0, 0], flanks[i, 1, 1] - flanks[i, 0, 1])
    d2 = np.nan
    d3 = np.nan
    if r > 0:
        n = line.shape[0]
        d2 = np.hypot(flanks[0, 0, 0] - line[0, 0], flanks[0, 0, 1] - line[0, 1])
        d3 = np.hypot(line[n - 1, 0] - flanks[r - 1, 1, 0], line[n - 1, 1] - flanks[r - 1, 1, 1])
    jump_points = np.empty((jump_idx.shape[0], 2), np.int64)
    for i in range(jump_idx.shape[0]):
        jump_points[i, 0] = line[jump_idx[i], 0]
        jump_points[i, 1] = line[jump_idx[i], 1]
    return runs, flanks, d1, d2, d3, stretches, spans, is_open, jump_points


@njit(cache=True)
def _select_line(blocked: np.ndarray, sx: int, sy: int, gx: int, gy: int, threshold: float):
    """:func:`_line_cells` and :func:`_select` in one compiled call (one dispatch per query)."""
    line = _line_cells(sx, sy, gx, gy)
    runs, flanks, d1, d2, d3, stretches, spans, is_open, jump_points = _select(blocked, line, threshold)
    return line, runs, flanks, d1, d2, d3, stretches, spans, is_open, jump_points


def select_jump_points(blocked: np.ndarray, start: tuple[int, int], goal: tuple[int, int],
                       threshold: int = 3) -> JumpPointSelection:
    """Select the jump points of S→G on the occupancy grid ``blocked`` (``[y, x]``, True = blocked).

    ``threshold`` is the least number of cells a free stretch must span to count as an open area.
    Start and goal must be free cells of the grid (the planner checks that first). Compiled: no
    per-cell Python.
    """
    if isinstance(threshold, bool) or not isinstance(threshold, (int, np.integer)) or threshold < 1:
        raise ValueError(f"jump_threshold must be an integer >= 1 (cells), got {threshold!r}")
    h, w = blocked.shape
    for x, y in (start, goal):           # the line's cells lie in the box spanned by S and G
        if not (0 <= x < w and 0 <= y < h):
            raise ValueError(f"the line from {tuple(start)} to {tuple(goal)} leaves the {w}x{h} map")
    if max(abs(goal[0] - start[0]), abs(goal[1] - start[1])) > 20_000:
        line = line_cells(start, goal)
        out = _select(blocked, line, float(threshold))
    else:
        line, *out = _select_line(blocked, int(start[0]), int(start[1]), int(goal[0]), int(goal[1]),
                                  float(threshold))
    runs, flanks, d1, d2, d3, stretches, spans, is_open, jump_points = out
    return JumpPointSelection(line, runs, flanks, d1, float(d2), float(d3), stretches, spans, is_open,
                              jump_points)


@njit(cache=True)
def _links(blocked: np.ndarray, line: np.ndarray, stretches: np.ndarray, is_open: np.ndarray,
           jump_points: np.ndarray) -> np.ndarray:
    out = np.empty((2 * jump_points.shape[0], 4), np.int64)
    m = 0
    j = 0
    for k in range(stretches.shape[0]):
        if not is_open[k]:
            continue
        jx = jump_points[j, 0]
        jy = jump_points[j, 1]
        j += 1
        for end in range(2):
            c = stretches[k, end]
            ex = line[c, 0]
            ey = line[c, 1]
            if max(abs(ex - jx), abs(ey - jy)) <= 2:
                continue                      # a neighbourhood move already joins them
            if segment_is_free(blocked, ex, ey, jx, jy):
                out[m, 0] = ex
                out[m, 1] = ey
                out[m, 2] = jx
                out[m, 3] = jy
                m += 1
    return out[:m].copy()


@njit(cache=True)
def _link_table(cells: np.ndarray, wp: int, pad: int) -> tuple:
    """Jump links ``(x0, y0, x1, y1)`` → a search's table on a padded flat grid (row stride ``wp``,
    ``pad`` cells of padding): both directions of each link as ``(source, target)`` flat cells,
    sorted by source, and their Euclidean lengths."""
    m = cells.shape[0]
    flat = np.empty((2 * m, 2), np.int64)
    for i in range(m):
        a = (cells[i, 1] + pad) * wp + cells[i, 0] + pad
        b = (cells[i, 3] + pad) * wp + cells[i, 2] + pad
        flat[2 * i, 0] = a
        flat[2 * i, 1] = b
        flat[2 * i + 1, 0] = b
        flat[2 * i + 1, 1] = a
    order = np.argsort(flat[:, 0], kind="mergesort")
    table = flat[order]
    cost = np.empty(2 * m, np.float64)
    for i in range(2 * m):
        u = table[i, 0]
        v = table[i, 1]
        cost[i] = np.hypot(float(v % wp - u % wp), float(v // wp - u // wp))
    return table, cost


@njit(cache=True)
def _links_and_table(blocked: np.ndarray, line: np.ndarray, stretches: np.ndarray, is_open: np.ndarray,
                     jump_points: np.ndarray, wp: int, pad: int) -> tuple:
    cells = _links(blocked, line, stretches, is_open, jump_points)
    table, cost = _link_table(cells, wp, pad)
    return cells, table, cost


def jump_link_table(blocked: np.ndarray, selection: JumpPointSelection, wp: int,
                    pad: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`jump_links` and, for a search on a padded flat grid, the directed table of
    :func:`_link_table`: ``(links (L, 4), table (2L, 2), lengths (2L,))`` in one compiled call."""
    return _links_and_table(blocked, selection.line, selection.stretches, selection.open,
                            selection.jump_points, wp, pad)


def jump_links(blocked: np.ndarray, selection: JumpPointSelection) -> np.ndarray:
    """The jump links of a selection, ``(L, 4)`` int ``(x0, y0, x1, y1)``: for each open stretch of
    S→G, its first and last free cell each joined to the stretch's jump point, where the straight
    segment passes ``segment_is_free`` and the two are more than a neighbourhood move apart.
    Undirected: the validity rule is symmetric. Compiled."""
    return _links(blocked, selection.line, selection.stretches, selection.open, selection.jump_points)
