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

from dataclasses import dataclass, field

import numpy as np

from planners.geometry import supercover


@dataclass(frozen=True)
class FreeStretch:
    """A maximal run of free cells on the line: first and last cell (x, y), span in cells."""

    first: tuple[int, int]
    last: tuple[int, int]
    span: float
    open: bool


@dataclass(frozen=True)
class JumpPointSelection:
    """Everything §2.1.2 computes, kept so it can be plotted and tested.

    ``line`` holds the supercover cells of S→G ordered from S to G; ``runs`` the ``(first, last)``
    index pairs (into ``line``) of each blocked run; ``flanks`` the free cells before/after each run;
    ``d1`` one distance per run; ``d2``/``d3`` as in the paper (``nan`` when the line is free);
    ``stretches`` the free stretches between runs; ``jump_points`` a ``(k, 2)`` int array ordered
    from S to G.
    """

    line: np.ndarray
    runs: list[tuple[int, int]] = field(default_factory=list)
    flanks: list[tuple[tuple[int, int], tuple[int, int]]] = field(default_factory=list)
    d1: list[float] = field(default_factory=list)
    d2: float = float("nan")
    d3: float = float("nan")
    stretches: list[FreeStretch] = field(default_factory=list)
    jump_points: np.ndarray = field(default_factory=lambda: np.empty((0, 2), np.int64))


def line_cells(start: tuple[int, int], goal: tuple[int, int]) -> np.ndarray:
    """Supercover cells of the centre-to-centre segment S→G, ordered from S to G.

    Cells are sorted by the projection of their centre on S→G (ties — the two cells touched at a
    lattice corner — by their distance to S, then by index, so the order is deterministic).
    """
    cells = supercover(start, goal)
    s = np.asarray(start, np.float64)
    d = np.asarray(goal, np.float64) - s
    rel = cells.astype(np.float64) - s
    proj = rel @ d
    dist = np.hypot(rel[:, 0], rel[:, 1])
    order = np.lexsort((cells[:, 1], cells[:, 0], dist, proj))
    return cells[order]


def _dist(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.hypot(*(np.asarray(a, np.float64) - np.asarray(b, np.float64))))


def select_jump_points(blocked: np.ndarray, start: tuple[int, int], goal: tuple[int, int],
                       threshold: int = 3) -> JumpPointSelection:
    """Select the jump points of S→G on the occupancy grid ``blocked`` (``[y, x]``, True = blocked).

    ``threshold`` is the least number of cells a free stretch must span to count as an open area.
    Start and goal must be free cells of the grid (the planner checks that first).
    """
    if isinstance(threshold, bool) or not isinstance(threshold, (int, np.integer)) or threshold < 1:
        raise ValueError(f"jump_threshold must be an integer >= 1 (cells), got {threshold!r}")
    line = line_cells(start, goal)
    h, w = blocked.shape
    inside = (line[:, 0] >= 0) & (line[:, 0] < w) & (line[:, 1] >= 0) & (line[:, 1] < h)
    if not inside.all():
        raise ValueError(f"the line from {tuple(start)} to {tuple(goal)} leaves the {w}x{h} map")
    occ = blocked[line[:, 1], line[:, 0]]
    # Blocked runs: rising and falling edges of the occupancy along the line.
    edges = np.diff(np.concatenate(([0], occ.astype(np.int8), [0])))
    run_first = np.flatnonzero(edges == 1)
    run_last = np.flatnonzero(edges == -1) - 1
    runs = [(int(a), int(b)) for a, b in zip(run_first, run_last, strict=True)]
    # Free stretches: the complement of the runs (S and G are free, so the line starts and ends free).
    free_first = np.concatenate(([0], run_last + 1))
    free_last = np.concatenate((run_first - 1, [len(line) - 1]))
    flanks = [(tuple(int(v) for v in line[a - 1]), tuple(int(v) for v in line[b + 1])) for a, b in runs]
    d1 = [_dist(line[a - 1], line[b + 1]) for a, b in runs]
    d2 = _dist(line[0], line[run_first[0] - 1]) if runs else float("nan")
    d3 = _dist(line[run_last[-1] + 1], line[-1]) if runs else float("nan")
    stretches: list[FreeStretch] = []
    jump_points: list[tuple[int, int]] = []
    for a, b in zip(free_first, free_last, strict=True):
        span = _dist(line[a], line[b]) + 1.0  # cells covered, counting both end cells
        is_open = span >= threshold - 1e-9
        stretches.append(FreeStretch(tuple(int(v) for v in line[a]), tuple(int(v) for v in line[b]),
                                     span, bool(is_open)))
        if is_open:
            # the jump point: the cell of the stretch nearest the midpoint of its two end centres
            mid = 0.5 * (line[a] + line[b]).astype(np.float64)
            seg = line[a:b + 1].astype(np.float64)
            k = int(np.argmin(np.hypot(seg[:, 0] - mid[0], seg[:, 1] - mid[1])))
            jump_points.append((int(line[a + k, 0]), int(line[a + k, 1])))
    jp = np.array(jump_points, dtype=np.int64).reshape(-1, 2)
    return JumpPointSelection(line, runs, flanks, d1, d2, d3, stretches, jp)
