"""BJA*: bidirectional jump-point A* of the paper (§2.1.1–2.1.4, Eq. 1–7).

Read top to bottom like the paper:

1. **24-neighbourhood (§2.1.1).** Moves ``(dx, dy)`` with ``max(|dx|, |dy|) <= 2`` cost their
   Euclidean length. The outer 16 are expanded only from a node whose 8 neighbours are all free
   (the open-area rule), and every move is legal only if its centre-to-centre segment touches no
   blocked cell (``segment_is_free``). Legality is precomputed once per grid as a 24-bit mask per
   cell with vectorised numpy (:func:`move_masks`): the search then tests one bit per move.
2. **Jump points (§2.1.2)** on the line S→G (:mod:`planners.search.jump_points`) split it into the
   piecewise intervals (S, J1, …, Jk, G).
3. **Meeting node (§2.1.3)** M, the free cell nearest the midpoint of S→G
   (:mod:`planners.search.meeting_node`). The forward search runs from S towards M, the backward
   search from G towards M, alternating one expansion each. They meet when a node closed on one side
   is reached by the other.
4. **Piecewise evaluation function (§2.1.4).** ``F(n) = G(n) + H_i(n)`` (Eq. 1, 7) in the interval i
   the node projects into, with ``H_i(n) = H(n) + C_i(n)`` (Eq. 6): ``H`` leads through the next
   jump point ahead to the side's target M, and the penalty term ``C_i`` grows exponentially with the
   distance ``d_n`` (Eq. 4) from the interval's segment beyond the safety band ε (Eq. 5).

``mode="fast"`` (the paper's behaviour, the default) stops at the first meeting. ``mode="exact"``
orders both searches by admissible, consistent front-to-end keys (no penalty, no way-points: β = 0)
and continues until the standard bidirectional bound ``μ <= max(min F_fwd, min F_bwd)`` proves the
cost optimal for the neighbourhood in use. Either mode is complete: if M cannot be reached the two
frontiers still meet wherever S and G are connected, and a search fails only when one side has
exhausted its component (no path exists).

Each improvement is a switch of one implementation: ``bja_star_1`` = jump points only
(unidirectional), ``bja_star_2`` = bidirectional only (no jump points).
"""

from __future__ import annotations

import time
import weakref
from typing import Any

import numpy as np
from numba import njit

from planners.geometry import supercover
from planners.grid import GridMap
from planners.result import PlanResult
from planners.search._heap import heap4_pop, heap4_push
from planners.search.jump_points import JumpPointSelection, select_jump_points
from planners.search.meeting_node import MeetingNode, find_meeting_node
from planners.search.neighbourhoods import MOVES_8, MOVES_24, move_costs

# ----------------------------------------------------------------------------- options
#: Penalty factor β of Eq. 5 (chosen by measurement, see README "BJA*").
DEFAULT_BETA = 0.5
#: Safety band ε of Eq. 5 in cells: no penalty while the node is within ε of its interval's segment.
DEFAULT_EPSILON = 2.0
#: The penalty stops growing beyond this distance (cells), keeping C_i bounded.
DEFAULT_D_CAP = 6.0
#: Base heuristic H of the fast mode (the admissible one is always used by the exact mode).
DEFAULT_HEURISTIC = "nbh"
#: Weight w of the base heuristic in the fast mode (the paper's "adaptive weights"; 1 = plain A*).
DEFAULT_WEIGHT = 1.0
#: How the two searches take turns: "strict" (one expansion each) or "cardinality" (the side with
#: the smaller open list expands next, Pohl 1971).
DEFAULT_ALTERNATION = "strict"
ALTERNATIONS = ("strict", "cardinality")

H_NBH, H_OCTILE, H_EUCLIDEAN, H_MANHATTAN = 0, 1, 2, 3
#: ``nbh``: the exact free-space cost of the neighbourhood in use (octile for 8, the 24-neighbourhood
#: norm for 24): admissible and consistent. ``manhattan`` is the paper's Eq. 2, ``euclidean`` Eq. 3.
HEURISTICS = {"nbh": H_NBH, "octile": H_OCTILE, "euclidean": H_EUCLIDEAN, "manhattan": H_MANHATTAN}
MODES = ("fast", "exact")
OPTIONS = ("jump_points", "bidirectional", "neighbourhood", "mode", "heuristic", "weight", "beta", "epsilon",
           "d_cap", "jump_threshold", "meeting_step", "alternation")

_SQRT2 = float(np.sqrt(2.0))
_SQRT5 = float(np.sqrt(5.0))


# ----------------------------------------------------------------------------- §2.1.1 moves
def _move_cells(moves: np.ndarray) -> list[np.ndarray]:
    """For each move, the cell offsets its centre-to-centre segment touches (supercover), source
    excluded."""
    out = []
    for dx, dy in moves:
        cells = supercover((0, 0), (int(dx), int(dy)))
        out.append(cells[(cells[:, 0] != 0) | (cells[:, 1] != 0)])
    return out


_MOVE_CELLS_24 = _move_cells(MOVES_24)
_MASK_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def move_masks(blocked: np.ndarray, neighbourhood: int = 24) -> np.ndarray:
    """Per-cell legality bit masks, flat ``[y * w + x]`` (uint32): bit k set iff the move
    ``MOVES_24[k]`` from that cell is legal — the cell and every cell the move's segment touches are
    free, and for the outer 16 moves (k >= 8) all 8 neighbours of the cell are free (open-area
    rule, §2.1.1). Vectorised numpy over the whole grid."""
    h, w = blocked.shape
    free = np.zeros((h + 4, w + 4), np.bool_)
    free[2:-2, 2:-2] = ~blocked

    def shifted(ox: int, oy: int) -> np.ndarray:
        return free[2 + oy:2 + oy + h, 2 + ox:2 + ox + w]

    here = shifted(0, 0)
    open_area = here.copy()
    for dx, dy in MOVES_8:
        open_area &= shifted(int(dx), int(dy))
    mask = np.zeros((h, w), np.uint32)
    count = 8 if neighbourhood == 8 else 24
    for k in range(count):
        ok = (open_area if k >= 8 else here).copy()
        for ox, oy in _MOVE_CELLS_24[k]:
            if k >= 8 and max(abs(int(ox)), abs(int(oy))) < 2:
                continue  # inner cells are free by the open-area rule
            ok &= shifted(int(ox), int(oy))
        mask |= ok.astype(np.uint32) << np.uint32(k)
    return mask.ravel()


def _masks_for(grid: GridMap, neighbourhood: int) -> np.ndarray:
    """:func:`move_masks`, cached per grid object (grids are read-only once built)."""
    per_grid = _MASK_CACHE.setdefault(grid, {})
    if neighbourhood not in per_grid:
        per_grid[neighbourhood] = move_masks(grid.blocked, neighbourhood)
    return per_grid[neighbourhood]


# ----------------------------------------------------------------------------- §2.1.4 Eq. 1–7
@njit(cache=True, inline="always")
def _norm(kind: int, dx: float, dy: float) -> float:
    """Base heuristic H between two points (Eq. 2, Eq. 3, octile, or the 24-neighbourhood norm)."""
    ax = abs(dx)
    ay = abs(dy)
    if kind == H_MANHATTAN:
        return ax + ay                                        # Eq. 2
    if kind == H_EUCLIDEAN:
        return np.sqrt(ax * ax + ay * ay)                     # Eq. 3
    a = max(ax, ay)
    b = min(ax, ay)
    if kind == H_OCTILE:
        return a + (_SQRT2 - 1.0) * b
    # 24-neighbourhood: combine the two moves spanning the cone the vector lies in
    if 2.0 * b <= a:
        return b * _SQRT5 + (a - 2.0 * b)                     # (2,1) and (1,0) moves
    return (a - b) * _SQRT5 + (2.0 * b - a) * _SQRT2          # (2,1) and (1,1) moves


@njit(cache=True, inline="always")
def _segment_distance(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> float:
    """Distance from (px, py) to the segment a–b (Eq. 4 when the foot falls inside the segment)."""
    ex = bx - ax
    ey = by - ay
    ll = ex * ex + ey * ey
    t = 0.0
    if ll > 0.0:
        t = ((px - ax) * ex + (py - ay) * ey) / ll
        t = min(1.0, max(0.0, t))
    qx = ax + t * ex - px
    qy = ay + t * ey - py
    return np.sqrt(qx * qx + qy * qy)


@njit(cache=True, inline="always")
def _piecewise_h(x: float, y: float, wp: np.ndarray, prog: np.ndarray, rem: np.ndarray, backward: bool,
                 iv: np.ndarray, ivt: np.ndarray, iveps: np.ndarray,
                 sx: float, sy: float, lx: float, ly: float, inv_l2: float,
                 kind: int, weight: float, beta: float, dspan: float, balanced: bool) -> float:
    """H_i(n) = H(n) + C_i(n) (Eq. 6) for one side of the search.

    ``t`` is the foot point of n on S→G (Eq. 4's projection; 0 at S, 1 at G). ``H`` is the base
    heuristic to the side's target through the meeting node: ``wp`` = (root, M, target) with
    ``prog`` their progress seen from the side and ``rem`` the H-cost from each to the target.
    The piecewise intervals ``iv`` = (S, J1, …, Jk, G) with progress ``ivt`` each have their own
    safety band ``iveps``; C_i is the penalty term (Eq. 5) on the distance to interval i's segment.
    """
    m = wp.shape[0]
    if balanced:
        # exact mode: the average potential (h(n, target) - h(n, root)) / 2 of each side; the two
        # sides' keys then sum to a lower bound on any S-G path through both frontiers
        return 0.5 * (_norm(kind, x - wp[m - 1, 0], y - wp[m - 1, 1])
                      - _norm(kind, x - wp[0, 0], y - wp[0, 1]))
    t = ((x - sx) * lx + (y - sy) * ly) * inv_l2
    p = 1.0 - t if backward else t
    i = 1
    while i < m - 1 and prog[i] <= p:
        i += 1
    hval = weight * (_norm(kind, x - wp[i, 0], y - wp[i, 1]) + rem[i])
    if beta > 0.0:
        k = iv.shape[0]
        j = 1
        while j < k - 1 and ivt[j] <= t:
            j += 1
        d = _segment_distance(x, y, iv[j - 1, 0], iv[j - 1, 1], iv[j, 0], iv[j, 1])       # Eq. 4
        eps = iveps[j - 1]
        if d > eps:
            hval += beta * (np.exp(min(d - eps, dspan)) - 1.0)                             # Eq. 5
    return hval


# ----------------------------------------------------------------------------- the search
_EMPTY_PATH = np.empty((0, 2), np.int64)
#: ties toward larger G folded into the open-list key, ``F - TIE_EPS·G`` (as in ``astar``): the
#: exact mode's cost is then optimal to a relative 2^-30.
TIE_EPS = 2.0**-30


@njit(cache=True)
def _chain_length(parent: np.ndarray, v: int, root: int) -> int:
    count = 1
    while v != root:
        v = parent[v]
        count += 1
    return count


@njit(cache=True)
def _search(mask: np.ndarray, h: int, w: int, moves: np.ndarray, costs: np.ndarray, nmoves: int,
            s: int, goal: int, bidirectional: bool, exact: bool, kind: int,
            wpf: np.ndarray, progf: np.ndarray, remf: np.ndarray,
            wpb: np.ndarray, progb: np.ndarray, remb: np.ndarray,
            iv: np.ndarray, ivt: np.ndarray, iveps: np.ndarray,
            weight: float, beta: float, dspan: float, alternation: int,
            g_f: np.ndarray, g_b: np.ndarray, par_f: np.ndarray, par_b: np.ndarray,
            mark_f: np.ndarray, mark_b: np.ndarray, base: int,
            kf: np.ndarray, nf: np.ndarray, kb: np.ndarray, nb: np.ndarray):
    """Forward (from S) and, if ``bidirectional``, backward (from G) best-first search.

    ``mark[n] < base``: unseen on that side; ``== base``: open; ``== base + 1``: closed. Buffers are
    reused across queries (``base`` grows by 2 per query), so nothing of size h·w is cleared.
    Returns ``(path, cost, expanded, generated, meet_u, meet_v, overflow)``; ``overflow`` means an
    open list ran out of room (the caller grows it and runs the query again; growing inside the
    loop would make numba reload the arrays at every access and cost a factor of ~3).
    """
    sx = float(s % w)
    sy = float(s // w)
    lx = float(goal % w) - sx
    ly = float(goal // w) - sy
    l2 = lx * lx + ly * ly
    inv_l2 = 1.0 / l2 if l2 > 0.0 else 0.0
    opened = base
    closed = base + 1
    offs = moves[:, 1] * w + moves[:, 0]        # flat index offset of each move
    balanced = exact and bidirectional
    # roots: S on the forward side, G on the backward side (each closed at its first expansion)
    g_f[s] = 0.0
    par_f[s] = s
    mark_f[s] = opened
    hs = _piecewise_h(sx, sy, wpf, progf, remf, False, iv, ivt, iveps, sx, sy, lx, ly, inv_l2,
                      kind, weight, beta, dspan, balanced)
    size_f = heap4_push(kf, nf, 0, hs, s)
    size_b = 0
    generated = 1
    if bidirectional:
        g_b[goal] = 0.0
        par_b[goal] = goal
        mark_b[goal] = opened
        hg = _piecewise_h(float(goal % w), float(goal // w), wpb, progb, remb, True,
                          iv, ivt, iveps, sx, sy, lx, ly, inv_l2, kind, weight, beta, dspan, balanced)
        size_b = heap4_push(kb, nb, 0, hg, goal)
        generated += 1
    expanded = 0
    best = np.inf          # μ: cost of the best S–G connection seen so far
    meet_u = -1            # the connection is meet_u (forward side) -> meet_v (backward side)
    meet_v = -1
    top_f = -np.inf
    top_b = -np.inf
    side = 0
    while True:
        if not bidirectional:
            forward = True
        elif alternation == 1:
            forward = size_f <= size_b     # Pohl's cardinality rule: grow the smaller frontier
        else:
            forward = side == 0            # strict alternation
        if forward:
            if size_f == 0:
                break
            top_f = kf[0]
            u, size_f = heap4_pop(kf, nf, size_f)
            if mark_f[u] == closed:
                continue
        else:
            if size_b == 0:
                break
            top_b = kb[0]
            u, size_b = heap4_pop(kb, nb, size_b)
            if mark_b[u] == closed:
                continue
        if bidirectional:
            side = 1 - side
        if balanced and best <= top_f + top_b:
            break          # the bidirectional bound: no cheaper connection can exist
        expanded += 1
        ux = u % w
        uy = u // w
        if forward:
            mark_f[u] = closed
            if not bidirectional:
                if u == goal:
                    best = g_f[u]
                    meet_u = u
                    meet_v = u
                    break
            elif mark_b[u] == closed and not exact:
                best = g_f[u] + g_b[u]
                meet_u = u
                meet_v = u
                break
            gu = g_f[u]
            met = False
            bits = mask[u]
            for k in range(nmoves):
                if not (bits >> k) & 1:
                    continue
                v = u + offs[k]
                ng = gu + costs[k]
                if bidirectional and mark_b[v] >= opened:
                    if not exact and mark_b[v] == closed:
                        # fast mode: the first meeting; keep the best link of this expansion
                        if ng + g_b[v] < best:
                            best = ng + g_b[v]
                            meet_u = u
                            meet_v = v
                        met = True
                        continue
                if mark_f[v] == closed:
                    continue
                if mark_f[v] < opened or ng < g_f[v]:
                    g_f[v] = ng
                    par_f[v] = u
                    mark_f[v] = opened
                    if exact and bidirectional and mark_b[v] >= opened and ng + g_b[v] < best:
                        best = ng + g_b[v]
                        meet_u = v
                        meet_v = v
                    hv = _piecewise_h(float(v % w), float(v // w), wpf, progf, remf, False,
                                      iv, ivt, iveps, sx, sy, lx, ly, inv_l2, kind, weight, beta, dspan,
                                      balanced)
                    if size_f >= kf.shape[0]:
                        return _EMPTY_PATH, np.inf, expanded, generated, -1, -1, True   # heap full
                    size_f = heap4_push(kf, nf, size_f, ng + hv - TIE_EPS * ng, v)
                    generated += 1
            if met:
                break
        else:
            mark_b[u] = closed
            if mark_f[u] == closed and not exact:
                best = g_f[u] + g_b[u]
                meet_u = u
                meet_v = u
                break
            gu = g_b[u]
            met = False
            for k in range(nmoves):
                # predecessor v with the move v -> u legal (the graph is directed: the open-area
                # rule is a property of the move's source)
                vx = ux - moves[k, 0]
                vy = uy - moves[k, 1]
                if vx < 0 or vy < 0 or vx >= w or vy >= h:
                    continue
                v = vy * w + vx
                if not (mask[v] >> k) & 1:
                    continue
                ng = gu + costs[k]
                if mark_f[v] >= opened:
                    if not exact and mark_f[v] == closed:
                        if g_f[v] + ng < best:
                            best = g_f[v] + ng
                            meet_u = v
                            meet_v = u
                        met = True
                        continue
                if mark_b[v] == closed:
                    continue
                if mark_b[v] < opened or ng < g_b[v]:
                    g_b[v] = ng
                    par_b[v] = u
                    mark_b[v] = opened
                    if exact and mark_f[v] >= opened and g_f[v] + ng < best:
                        best = g_f[v] + ng
                        meet_u = v
                        meet_v = v
                    hv = _piecewise_h(float(vx), float(vy), wpb, progb, remb, True,
                                      iv, ivt, iveps, sx, sy, lx, ly, inv_l2, kind, weight, beta, dspan,
                                      balanced)
                    if size_b >= kb.shape[0]:
                        return _EMPTY_PATH, np.inf, expanded, generated, -1, -1, True
                    size_b = heap4_push(kb, nb, size_b, ng + hv - TIE_EPS * ng, v)
                    generated += 1
            if met:
                break
    if meet_u < 0:
        return _EMPTY_PATH, np.inf, expanded, generated, -1, -1, False
    # path: S ... meet_u (forward parents), then meet_v ... G (backward parents)
    nf_len = _chain_length(par_f, meet_u, s)
    nb_len = 0
    if bidirectional:
        nb_len = _chain_length(par_b, meet_v, goal)
        if meet_u == meet_v:
            nb_len -= 1
    path = np.empty((nf_len + nb_len, 2), np.int64)
    v = meet_u
    for i in range(nf_len - 1, -1, -1):
        path[i, 0] = v % w
        path[i, 1] = v // w
        v = par_f[v]
    if bidirectional:
        v = meet_v if meet_u != meet_v else par_b[meet_v]
        for i in range(nf_len, nf_len + nb_len):
            path[i, 0] = v % w
            path[i, 1] = v // w
            v = par_b[v]
    return path, best, expanded, generated, meet_u, meet_v, False


# ----------------------------------------------------------------------------- workspace
class _Workspace:
    """Search buffers reused across queries on grids of the same size (stamped, never cleared)."""

    def __init__(self, n: int) -> None:
        self.g_f = np.empty(n, np.float64)
        self.g_b = np.empty(n, np.float64)
        self.par_f = np.empty(n, np.int64)
        self.par_b = np.empty(n, np.int64)
        self.mark_f = np.zeros(n, np.int64)
        self.mark_b = np.zeros(n, np.int64)
        self.base = 2
        self.heap_f = self.heap_b = ()
        self.grow_heaps(2 * n + 64)

    def grow_heaps(self, cap: int) -> None:
        """(Re)allocate both open lists with room for ``cap`` entries each."""
        self.heap_f = (np.empty(cap, np.float64), np.empty(cap, np.int32))
        self.heap_b = (np.empty(cap, np.float64), np.empty(cap, np.int32))

    def next_base(self) -> int:
        self.base += 2
        return self.base


_WORKSPACES: dict[int, _Workspace] = {}


def _workspace(n: int) -> _Workspace:
    if n not in _WORKSPACES:
        if len(_WORKSPACES) >= 4:
            _WORKSPACES.pop(next(iter(_WORKSPACES)))
        _WORKSPACES[n] = _Workspace(n)
    return _WORKSPACES[n]


# ----------------------------------------------------------------------------- way-points
def _waypoints(points: list[tuple[int, int]], progress: np.ndarray,
               kind: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Way-points of one side (root first, target last; repeats dropped), their progress from that
    side, and the H-cost from each way-point to the target along the way-points."""
    keep = [0] + [i for i in range(1, len(points)) if points[i] != points[i - 1]]
    if len(keep) == 1:
        keep.append(0)
    wp = np.array([points[i] for i in keep], np.float64)
    prog = np.array([progress[i] for i in keep], np.float64)
    rem = np.zeros(len(keep), np.float64)
    for i in range(len(keep) - 2, -1, -1):
        rem[i] = rem[i + 1] + _norm(kind, wp[i, 0] - wp[i + 1, 0], wp[i, 1] - wp[i + 1, 1])
    return wp, prog, rem


def _progress(cells, start: tuple[int, int], goal: tuple[int, int]) -> np.ndarray:
    """Projection parameter t of each cell on S→G (0 at S, 1 at G)."""
    d = np.subtract(goal, start).astype(np.float64)
    l2 = float(d @ d)
    if l2 == 0.0:
        return np.zeros(len(cells))
    return (np.asarray(cells, np.float64).reshape(-1, 2) - start) @ d / l2


def _intervals(s: tuple[int, int], g: tuple[int, int], jumps: list[tuple[int, int]],
               selection: JumpPointSelection | None, epsilon: float):
    """The piecewise intervals (S, J1, …, Jk, G): end points, their progress t on S→G, and each
    interval's safety band: ε widened by half the longest blocked run (d1) the line crosses inside
    the interval, so the detour around an obstacle on the line is not penalised while the open
    stretches keep the tight band ε."""
    pts = [s] + [j for j in jumps if j != s and j != g] + [g]
    iv = np.array(pts, np.float64)
    ivt = _progress(pts, s, g)
    iveps = np.full(len(pts) - 1, epsilon)
    if selection is not None and len(selection.runs):
        t_run = _progress(selection.flanks.mean(axis=1), s, g)         # each run's centre on S→G
        which = np.clip(np.searchsorted(ivt, t_run, side="right") - 1, 0, len(iveps) - 1)
        np.maximum.at(iveps, which, epsilon + 0.5 * selection.d1)
    return iv, ivt, iveps


# ----------------------------------------------------------------------------- public API
def _check_options(name: str, options: dict[str, Any]) -> dict[str, Any]:
    unknown = sorted(set(options) - set(OPTIONS))
    if unknown:
        raise ValueError(f"{name}: unknown option(s) {unknown}; valid options are {list(OPTIONS)}")
    opt = {"jump_points": True, "bidirectional": True, "neighbourhood": 24, "mode": "fast",
           "heuristic": None, "weight": DEFAULT_WEIGHT, "beta": DEFAULT_BETA, "epsilon": DEFAULT_EPSILON,
           "d_cap": DEFAULT_D_CAP,
           "jump_threshold": 3, "meeting_step": 10,
           "alternation": DEFAULT_ALTERNATION}
    opt.update(options)
    for key in ("jump_points", "bidirectional"):
        if not isinstance(opt[key], (bool, np.bool_)):
            raise ValueError(f"{name}: option {key} must be True or False, got {opt[key]!r}")
    if opt["neighbourhood"] not in (8, 24) or isinstance(opt["neighbourhood"], bool):
        raise ValueError(f"{name}: option neighbourhood must be 8 or 24, got {opt['neighbourhood']!r}")
    if opt["mode"] not in MODES:
        raise ValueError(f"{name}: option mode must be one of {MODES}, got {opt['mode']!r}")
    if opt["alternation"] not in ALTERNATIONS:
        raise ValueError(f"{name}: option alternation must be one of {ALTERNATIONS}, "
                         f"got {opt['alternation']!r}")
    if opt["heuristic"] is not None and opt["heuristic"] not in HEURISTICS:
        raise ValueError(f"{name}: option heuristic must be one of {sorted(HEURISTICS)}, "
                         f"got {opt['heuristic']!r}")
    admissible = {None, "nbh", "euclidean"} | ({"octile"} if opt["neighbourhood"] == 8 else set())
    if opt["mode"] == "exact" and opt["heuristic"] not in admissible:
        raise ValueError(f"{name}: mode='exact' needs an admissible heuristic "
                         f"({sorted(h for h in admissible if h)}), got heuristic={opt['heuristic']!r}")
    if opt["mode"] == "exact" and opt["weight"] != 1.0 and "weight" in options:
        raise ValueError(f"{name}: mode='exact' needs weight=1 (an inflated heuristic is not admissible)")
    for key in ("weight", "beta", "epsilon", "d_cap"):
        val = opt[key]
        if isinstance(val, bool) or not isinstance(val, (int, float, np.floating, np.integer)) \
                or not np.isfinite(val) or val < 0:
            raise ValueError(f"{name}: option {key} must be a finite number >= 0, got {val!r}")
    if opt["d_cap"] < opt["epsilon"]:
        raise ValueError(f"{name}: option d_cap ({opt['d_cap']}) must be >= epsilon ({opt['epsilon']})")
    return opt


def bja_star(grid: GridMap | np.ndarray, start: tuple[int, int], goal: tuple[int, int],
             **options: Any) -> PlanResult:
    """BJA* (paper §2.1) from ``start`` to ``goal`` (cells ``(x, y)``).

    Options (each improvement is a switch; unknown options raise ``ValueError``):

    * ``jump_points=True`` — jump points on S→G split the piecewise heuristic (§2.1.2);
    * ``bidirectional=True`` — forward and backward search towards the meeting node (§2.1.3);
    * ``neighbourhood=24`` — 24 (with the open-area rule) or 8 (§2.1.1);
    * ``mode="fast"`` — stop at the first meeting (the paper); ``"exact"``: optimal for the
      neighbourhood (admissible keys, bidirectional bound);
    * ``heuristic=None`` — base H of the fast mode: ``"nbh"`` (default; the neighbourhood's
      free-space cost), ``"octile"``, ``"euclidean"`` (Eq. 3), ``"manhattan"`` (Eq. 2);
    * ``beta``, ``epsilon``, ``d_cap`` — penalty term ``C_i = β·(exp(min(d_n, d_cap) − ε) − 1)`` for
      ``d_n > ε`` (Eq. 5); ``beta=0`` switches it off;
    * ``jump_threshold=3`` — cells a free stretch of S→G must span to get a jump point;
    * ``meeting_step=10`` — the step m of the meeting-node search (Fig. 4).

    ``result.info`` holds ``jump_points`` (k×2), ``meeting_node``, ``intervals`` (the way-point
    polylines of each side), ``cost``, ``mode`` and the full ``jump_selection``/``meeting`` records.
    """
    return _bja(grid, start, goal, "bja_star", options)


def bja_star_1(grid: GridMap | np.ndarray, start: tuple[int, int], goal: tuple[int, int],
               **options: Any) -> PlanResult:
    """BJA*-1, the paper's first ablation: jump points only (unidirectional search, no meeting node)."""
    return _ablation(grid, start, goal, "bja_star_1", options, jump_points=True, bidirectional=False)


def bja_star_2(grid: GridMap | np.ndarray, start: tuple[int, int], goal: tuple[int, int],
               **options: Any) -> PlanResult:
    """BJA*-2, the paper's second ablation: bidirectional search with the meeting node, no jump points."""
    return _ablation(grid, start, goal, "bja_star_2", options, jump_points=False, bidirectional=True)


def _ablation(grid, start, goal, name: str, options: dict[str, Any], **fixed: bool) -> PlanResult:
    for key, val in fixed.items():
        if key in options and options[key] != val:
            raise ValueError(f"{name} fixes {key}={val}; use bja_star to change it")
    return _bja(grid, start, goal, name, {**options, **fixed})


def _bja(grid: GridMap | np.ndarray, start, goal, name: str, options: dict[str, Any]) -> PlanResult:
    opt = _check_options(name, options)
    if not isinstance(grid, GridMap):
        grid = GridMap.from_array(grid)
    s = grid.check_cell(start, "start")
    g = grid.check_cell(goal, "goal")
    t0 = time.perf_counter()
    exact = opt["mode"] == "exact"
    bidirectional = bool(opt["bidirectional"])
    nbh = int(opt["neighbourhood"])
    hname = opt["heuristic"] or ("nbh" if exact else DEFAULT_HEURISTIC)
    kind = HEURISTICS[hname]
    if hname == "nbh" and nbh == 8:
        kind = H_OCTILE
    beta = 0.0 if exact else float(opt["beta"])
    weight = 1.0 if exact else float(opt["weight"])
    blocked = grid.blocked
    # §2.1.2 jump points and §2.1.3 meeting node (computed in both modes so they can be plotted)
    selection: JumpPointSelection | None = None
    jumps: list[tuple[int, int]] = []
    if opt["jump_points"]:
        selection = select_jump_points(blocked, s, g, int(opt["jump_threshold"]))
        jumps = [tuple(int(c) for c in j) for j in selection.jump_points]
    meeting: MeetingNode | None = None
    if bidirectional:
        meeting = find_meeting_node(blocked, s, g, int(opt["meeting_step"]))
    info: dict[str, Any] = {
        "mode": opt["mode"], "jump_points": np.array(jumps, np.int64).reshape(-1, 2),
        "meeting_node": meeting.cell if meeting else None, "jump_selection": selection,
        "meeting": meeting, "heuristic": hname, "beta": beta, "epsilon": float(opt["epsilon"]),
        "d_cap": float(opt["d_cap"]), "neighbourhood": nbh, "bidirectional": bidirectional,
    }
    if s == g:
        info.update(cost=0.0, intervals={"forward": np.array([s], np.int64)}, meet=(s, s))
        return PlanResult(True, np.array([s], np.int64), 1, 1, time.perf_counter() - t0, "ok", name, info)
    # §2.1.4 the base heuristic H leads each side to its target through the meeting node
    fpts = [s, meeting.cell, g] if bidirectional and not exact else [s, g]
    bpts = fpts[::-1]
    wpf, progf, remf = _waypoints(fpts, _progress(fpts, s, g), kind)
    wpb, progb, remb = _waypoints(bpts, 1.0 - _progress(bpts, s, g), kind)
    # ... and the piecewise intervals (S, J1, ..., Jk, G) carry the penalty term, each with its band
    iv, ivt, iveps = _intervals(s, g, jumps, selection, float(opt["epsilon"]))
    info["intervals"] = {"points": iv.astype(np.int64), "epsilon": iveps,
                         "heuristic_forward": wpf.astype(np.int64)}
    if bidirectional:
        info["intervals"]["heuristic_backward"] = wpb.astype(np.int64)
    # §2.1.1 move legality (cached per grid)
    mask = _masks_for(grid, nbh)
    moves = MOVES_24
    costs = move_costs(MOVES_24)
    ws = _workspace(grid.height * grid.width)
    while True:
        out = _search(mask, grid.height, grid.width, moves, costs, nbh,
                      s[1] * grid.width + s[0], g[1] * grid.width + g[0], bidirectional, exact, kind,
                      wpf, progf, remf, wpb, progb, remb, iv, ivt, iveps,
                      weight, beta, float(opt["d_cap"]) - float(opt["epsilon"]),
                      ALTERNATIONS.index(opt["alternation"]),
                      ws.g_f, ws.g_b, ws.par_f, ws.par_b, ws.mark_f, ws.mark_b, ws.next_base(),
                      *ws.heap_f, *ws.heap_b)
        path, cost, expanded, generated, meet_u, meet_v, overflow = out
        if not overflow:
            break
        ws.grow_heaps(2 * len(ws.heap_f[0]))     # rare: the buffers stay grown for later queries
    dt = time.perf_counter() - t0
    if len(path) == 0:
        return PlanResult.failure(f"no path from {s} to {g}: the goal is not reachable", method=name,
                                  expanded=int(expanded), generated=int(generated), time_s=dt, info=info)
    w = grid.width
    info.update(cost=float(cost), meet=((meet_u % w, meet_u // w), (meet_v % w, meet_v // w)))
    return PlanResult(True, path, int(expanded), int(generated), dt, "ok", name, info)
