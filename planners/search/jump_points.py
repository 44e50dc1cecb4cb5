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

from dataclasses import dataclass

import numpy as np

from planners.geometry import supercover


@dataclass(frozen=True)
class JumpPointSelection:
    """Everything §2.1.2 computes, kept so it can be plotted and tested (all numpy arrays).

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


def line_cells(start: tuple[int, int], goal: tuple[int, int]) -> np.ndarray:
    """Supercover cells of the centre-to-centre segment S→G, ordered from S to G.

    Cells are sorted by the projection of their centre on S→G (ties — the two cells touched at a
    lattice corner — by their distance to S, then by index, so the order is deterministic).
    """
    cells = supercover(start, goal)
    s = np.asarray(start, np.float64)
    d = np.asarray(goal, np.float64) - s
    rel = cells - s
    proj = rel @ d
    dist = np.hypot(rel[:, 0], rel[:, 1])
    order = np.lexsort((cells[:, 1], cells[:, 0], dist, proj))
    return cells[order]


def _dist(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Euclidean distances between matching rows of two ``(n, 2)`` cell arrays."""
    d = (a - b).astype(np.float64)
    return np.hypot(d[:, 0], d[:, 1])


def select_jump_points(blocked: np.ndarray, start: tuple[int, int], goal: tuple[int, int],
                       threshold: int = 3) -> JumpPointSelection:
    """Select the jump points of S→G on the occupancy grid ``blocked`` (``[y, x]``, True = blocked).

    ``threshold`` is the least number of cells a free stretch must span to count as an open area.
    Start and goal must be free cells of the grid (the planner checks that first). Vectorised:
    no per-cell Python.
    """
    if isinstance(threshold, bool) or not isinstance(threshold, (int, np.integer)) or threshold < 1:
        raise ValueError(f"jump_threshold must be an integer >= 1 (cells), got {threshold!r}")
    line = line_cells(start, goal)
    h, w = blocked.shape
    if line[:, 0].min() < 0 or line[:, 1].min() < 0 or line[:, 0].max() >= w or line[:, 1].max() >= h:
        raise ValueError(f"the line from {tuple(start)} to {tuple(goal)} leaves the {w}x{h} map")
    occ = blocked[line[:, 1], line[:, 0]]
    # Blocked runs: rising and falling edges of the occupancy along the line.
    edges = np.diff(occ.astype(np.int8), prepend=np.int8(0), append=np.int8(0))
    run_first = np.flatnonzero(edges == 1)
    run_last = np.flatnonzero(edges == -1) - 1
    runs = np.stack([run_first, run_last], axis=1)
    # The nearest free cells in front of and behind each run, and the paper's d1, d2, d3.
    before, after = line[run_first - 1], line[run_last + 1]
    flanks = np.stack([before, after], axis=1)
    d1 = _dist(before, after)
    d2 = float(_dist(line[:1], before[:1])[0]) if len(runs) else float("nan")
    d3 = float(_dist(after[-1:], line[-1:])[0]) if len(runs) else float("nan")
    # Free stretches: the complement of the runs (S and G are free, so the line starts and ends free).
    free_first = np.concatenate(([0], run_last + 1))
    free_last = np.concatenate((run_first - 1, [len(line) - 1]))
    spans = _dist(line[free_first], line[free_last]) + 1.0   # cells covered, counting both ends
    is_open = spans >= threshold - 1e-9
    # The jump point of an open stretch: its cell nearest the midpoint of the stretch's end centres.
    stretch_of = np.cumsum(np.diff(occ.astype(np.int8), prepend=np.int8(0)) == -1)   # per cell
    mids = 0.5 * (line[free_first] + line[free_last])
    dist = np.hypot(line[:, 0] - mids[stretch_of, 0], line[:, 1] - mids[stretch_of, 1])
    dist[occ] = np.inf
    order = np.lexsort((dist, stretch_of))              # per stretch, nearest to its midpoint first
    first_of = order[np.searchsorted(stretch_of[order], np.flatnonzero(is_open))]
    jump_points = line[np.sort(first_of)].reshape(-1, 2)
    return JumpPointSelection(line, runs, flanks, d1, d2, d3, np.stack([free_first, free_last], axis=1),
                              spans, is_open, jump_points)
