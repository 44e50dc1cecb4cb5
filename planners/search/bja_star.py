"""BJA*: bidirectional jump-point A* of the paper (§2.1.1–2.1.4, Eq. 1–7).

Read top to bottom like the paper:

1. **24-neighbourhood (§2.1.1).** Moves ``(dx, dy)`` with ``max(|dx|, |dy|) <= 2`` cost their
   Euclidean length. The outer 16 are expanded only from a node whose 8 neighbours are all free
   (the open-area rule), and every move is legal only if its centre-to-centre segment touches no
   blocked cell (``segment_is_free``). Legality is precomputed once per grid as a 24-bit mask per
   cell with vectorised numpy (:func:`move_masks`): the search then tests one bit per move.
2. **Jump points (§2.1.2)** on the line S→G (:mod:`planners.search.jump_points`) split it into the
   piecewise intervals (S, J1, …, Jk, G); each interval's safety band widens with the obstacles
   (d1) the line crosses inside it. In the fast mode the *jump links* — straight, legal steps from
   each open stretch's ends to its jump point — are relaxed like moves ("skipping meaningless
   intermediate nodes"), so the search crosses an open stretch of S→G in one step.
3. **Meeting node (§2.1.3)** M, the free cell nearest the midpoint of S→G
   (:mod:`planners.search.meeting_node`). The forward search runs from S, the backward search
   from G, alternating one expansion each; they meet when a node closed on one side is reached by
   the other. M guides each side's H with the weight λ = ``meeting_weight``: H adds λ times the
   detour by way of M (λ = 1: head for M first, the literal reading; the default λ = 0 and the
   reasons are in ``docs/bja_star.md``).
4. **Piecewise evaluation function (§2.1.4).** ``F(n) = G(n) + w_i·H(n) + C_i(n)`` (Eq. 1, 6, 7) in
   the interval i the node projects into: ``H`` is the free-space cost to the side's target,
   ``w_i`` the interval's adaptive weight (``weight``; ``dense_weight`` where S→G crosses an
   obstacle inside the interval), and the penalty term ``C_i`` grows exponentially with the
   distance ``d_n`` (Eq. 4) from the interval's segment beyond its safety band ε_i (Eq. 5).

5. **Key nodes (§2.1.2, "focus only on the key nodes").** In the fast mode the search's path is
   reduced to its key nodes by :func:`planners.search.straighten.straighten` (``straighten=True``):
   valid, never longer, the alternating moves of a near-straight run replaced by their chord and
   pairs of turns merged into one where a free cell sees both neighbours (``info["search_path"]``
   keeps the search's own path).

Before any search, :func:`planners.search.reachability.reachable` (region labels cached per grid)
answers "no path" at once when S and G lie in different free regions.

Speed: legality masks per grid (forward and backward, so both sides test one bit per move and no
move leaves the padded map), both sides' ``g``/parent/stamp in one ``2n`` buffer per grid (a side
switch is an index offset, not an array swap, which numba would pay a reference count for), the
heuristic inline in the kernel with scalar way-points, indexed 4-ary open lists with decrease-key
(a 24-neighbourhood node's cost improves often while it is open), ``H_i`` computed once per node
and side (decrease-keys reuse it), the moves the parent's own legal moves dominate skipped with
three byte look-ups (:func:`_dominance_table`: they can never lower a cost, so results are
identical) and the generation stamps of ``workspace.py`` (nothing of size n is cleared per
query).

``mode="fast"`` (the paper's behaviour, the default) stops at the first meeting. ``mode="exact"``
orders both searches by admissible, consistent keys (no penalty, no way-points, no weight: the
average potentials ``±(h(n, G) − h(n, S)) / 2``) and continues until the bidirectional bound
``top_F + top_B >= μ`` proves the cost optimal for the neighbourhood in use. Either mode is
complete: if M cannot be reached the two frontiers still meet wherever S and G are connected, and a
search fails only when one side has exhausted its component (no path exists).

Each improvement is a switch of one implementation; the ablations of §3.1.3 fix the switches of
one component each: ``bja_star_1`` = the jump-point optimisation search only (24-neighbourhood,
jump points, piecewise evaluation function, key nodes; unidirectional), ``bja_star_2`` = the
bidirectional search only (8-neighbourhood, ``F = G + H``, meeting node).
"""

from __future__ import annotations

import time
import weakref
from typing import Any

import numpy as np
from numba import njit
from numba.cpython.unsafe.numbers import trailing_zeros

from planners.checks import number
from planners.geometry import point_segment_distance, supercover
from planners.grid import GridMap, register_cache
from planners.result import PlanResult
from planners.search._heap import heap4_new, pop, sift_up
from planners.search.astar import trace_path
from planners.search.jump_points import JumpPointSelection, jump_link_table, select_jump_points
from planners.search.meeting_node import MeetingNode, find_meeting_node
from planners.search.neighbourhoods import MOVES_8, MOVES_24, move_costs
from planners.search.open_list import TIE_EPS
from planners.search.reachability import reachable, unreachable_reason
from planners.search.straighten import straighten
from planners.search.workspace import PAD, SearchSide, Workspace, workspace

# ----------------------------------------------------------------------------- options
#: Penalty factor β of Eq. 5 (checked with ``epsilon`` and ``d_cap`` by ``benchmarks/bja_star_sweep.py``,
#: which tunes off the report set; see ``docs/bja_star.md``).
DEFAULT_BETA = 0.02
#: Safety band ε of Eq. 5 in cells: no penalty while the node is within ε of its interval's segment.
DEFAULT_EPSILON = 2.0
#: The penalty stops growing beyond this distance (cells), keeping C_i bounded.
DEFAULT_D_CAP = 6.0
#: Base heuristic H of the fast mode (the admissible one is always used by the exact mode).
DEFAULT_HEURISTIC = "nbh"
#: Weight w of the base heuristic in the fast mode (the paper's "adaptive weights" are never defined;
#: 1 = none; checked by ``benchmarks/bja_star_sweep.py``, see ``docs/bja_star.md``).
DEFAULT_WEIGHT = 2.0
#: Weight in the intervals where S→G crosses an obstacle (None: ``weight`` everywhere).
DEFAULT_DENSE_WEIGHT: float | None = None
#: Weight λ of the meeting node's guidance: each side's H adds λ times the detour by way of M
#: (1 = head for M first, the literal reading; 0 = no guidance).
DEFAULT_MEETING_WEIGHT = 0.0
#: How the two searches take turns: "strict" (one expansion each) or "cardinality" (the side with
#: the smaller open list expands next, Pohl 1971).
DEFAULT_ALTERNATION = "strict"
ALTERNATIONS = ("strict", "cardinality")

H_NBH, H_OCTILE, H_EUCLIDEAN, H_MANHATTAN = 0, 1, 2, 3
#: ``nbh``: the exact free-space cost of the neighbourhood in use (octile for 8, the 24-neighbourhood
#: norm for 24): admissible and consistent. ``manhattan`` is the paper's Eq. 2, ``euclidean`` Eq. 3.
HEURISTICS = {"nbh": H_NBH, "octile": H_OCTILE, "euclidean": H_EUCLIDEAN, "manhattan": H_MANHATTAN}
MODES = ("fast", "exact")
OPTIONS = ("jump_points", "bidirectional", "neighbourhood", "mode", "heuristic", "weight", "dense_weight",
           "beta", "epsilon", "d_cap", "jump_threshold", "meeting_step", "meeting_weight", "alternation",
           "double_moves", "jump_links", "straighten", "record_expanded")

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
_COSTS_24 = move_costs(MOVES_24)                  # Euclidean length of each move
_MOVES_X = MOVES_24[:, 0].astype(np.float64)
_MOVES_Y = MOVES_24[:, 1].astype(np.float64)
#: bits of the "double" moves (±2, 0), (0, ±2), (±2, ±2): each is two inner moves of the same
#: direction, and where it is legal (open area, both halves free) so are its two halves at the same
#: total cost — it never shortens a path, it only skips a node, at the price of one more relaxation
#: per open-area expansion. ``double_moves=False`` drops them (costs unchanged, cheaper expansions,
#: more of them).
DOUBLE_MOVES = np.uint32(sum(1 << k for k, (dx, dy) in enumerate(MOVES_24.tolist())
                             if max(abs(dx), abs(dy)) == 2 and dx % 2 == 0 and dy % 2 == 0))


def _dominance_table() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For a node u entered by move kp from its parent p (``u = p + move kp``): the moves k of u
    whose target ``t = u + move k`` is p itself or one move k2 from p (``t = p + move k2``). Where
    that move k2 is legal from p, relaxing u→t can never lower G(t): p, closed before u, offered t
    ``G(p) + |k2|`` and ``G(u) + |k| = G(p) + |kp| + |k| >= G(p) + |k2|`` (triangle inequality). So
    the search skips those moves. Returns ``(move_at, ptr, pairs)``: ``move_at[(dy + 2) * 5 + dx + 2]``
    the index of move (dx, dy) (-1 for (0, 0)), and the (k, k2) pairs of kp at
    ``pairs[ptr[kp]:ptr[kp + 1]]`` (k2 = -1: t is p)."""
    move_at = np.full(25, -1, np.int64)
    for k, (dx, dy) in enumerate(MOVES_24.tolist()):
        move_at[(dy + 2) * 5 + dx + 2] = k
    ptr, pairs = [0], []
    for kx, ky in MOVES_24.tolist():
        for k, (dx, dy) in enumerate(MOVES_24.tolist()):
            ex, ey = kx + dx, ky + dy
            if max(abs(ex), abs(ey)) <= 2:
                pairs.append((k, int(move_at[(ey + 2) * 5 + ex + 2])))
        ptr.append(len(pairs))
    return move_at, np.array(ptr, np.int64), np.array(pairs, np.int64)


_MOVE_AT, _DOM_PTR, _DOM_PAIRS = _dominance_table()


def _dominance_bytes() -> np.ndarray:
    """The dominated moves as byte look-ups: ``table[kp, j, b]`` = the moves of u (bit mask) made
    redundant by the legal moves of p among bits ``8j … 8j + 7`` when those bits of p's mask are
    ``b``; ``table[kp, 3, 0]`` the move back to p itself. Three look-ups per expansion then give
    the whole mask instead of a loop over every pair."""
    table = np.zeros((24, 4, 256), np.uint32)
    for kp in range(24):
        for k, k2 in _DOM_PAIRS[_DOM_PTR[kp]:_DOM_PTR[kp + 1]].tolist():
            if k2 < 0:
                table[kp, 3, 0] |= np.uint32(1 << k)
                continue
            j, bit = divmod(k2, 8)
            for b in range(256):
                if b >> bit & 1:
                    table[kp, j, b] |= np.uint32(1 << k)
    return table


_DOM_BYTES = _dominance_bytes()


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


# ----------------------------------------------------------------------------- the search
# ties toward larger G are folded into the open-list key, ``F - TIE_EPS·G`` (``open_list.TIE_EPS``,
# as in A*): the exact mode's cost is then optimal to a relative 2^-30.


@njit(cache=True)
def _forward_first(forward: bool, u: int, v: int) -> tuple[int, int]:
    """A link u→v found by the side expanding ``u``, as (forward-tree end, backward-tree end)."""
    if forward:
        return u, v
    return v, u


@njit(cache=True)
def _search(masks: np.ndarray, n: int, wp: int, offs: np.ndarray, mvx: np.ndarray, mvy: np.ndarray,
            costs: np.ndarray,
            s: int, goal: int, bidirectional: bool, exact: bool, kind: int,
            ways: np.ndarray, iv: np.ndarray, ivt: np.ndarray, iveps: np.ndarray, ivw: np.ndarray,
            guide: float, beta: float, dspan: float, alternation: int, links: np.ndarray,
            link_cost: np.ndarray,
            g: np.ndarray, par: np.ndarray, st: np.ndarray, pos: np.ndarray, hb: np.ndarray, gen: int,
            kf: np.ndarray, nf: np.ndarray, kb: np.ndarray, nb: np.ndarray):
    """Forward (from S) and, if ``bidirectional``, backward (from G) best-first search on the padded
    flat grid of a :class:`~planners.search.workspace.Workspace` (``n`` cells, row stride ``wp``;
    the coordinates in ``ways`` and ``iv`` are padded ones too).

    Both sides live in one set of buffers of ``2n`` entries — the forward side at ``[0, n)``, the
    backward side at ``[n, 2n)`` — so switching sides is an index offset, not an array swap:
    ``masks[u]`` bit k: the move k from u is legal; ``masks[n + u]`` bit k: the move k *into* u
    (from ``u - offs[k]``) is legal, so the backward side relaxes predecessors with one bit test
    too and no move ever leaves the map. ``g``, ``par`` (side-local parent, -1 at the root) and
    ``st`` follow the workspace's generation stamps (``st == gen`` open, ``gen + 1`` closed); the
    open lists are indexed 4-ary heaps (``pos[me + v]`` = v's slot while it is open, decrease-key
    on a cheaper G, so each holds every open node once and ``n + 1`` entries suffice). Returns
    ``links`` holds the jump links of §2.1.2 as directed ``(source, target)`` rows of padded flat
    cells (both directions of each), sorted by source, with their lengths in ``link_cost``; they
    are relaxed after the moves of their source. Returns
    ``(cost, expanded, generated, meet_u, meet_v)``: the joining link runs from ``meet_u`` (forward tree) to
    ``meet_v`` (backward tree); ``meet_u < 0`` when no path exists.
    """
    sx = float(s % wp)
    sy = float(s // wp)
    lx = float(goal % wp) - sx
    ly = float(goal // wp) - sy
    l2 = lx * lx + ly * ly
    inv_l2 = 1.0 / l2 if l2 > 0.0 else 0.0
    opened = gen
    closed = gen + 1
    balanced = exact and bidirectional
    cap_exp = np.exp(dspan) - 1.0               # exp(d_cap - ε) - 1, the penalty's ceiling / β
    nseg = iv.shape[0] - 1
    nlinks = links.shape[0]
    # roots: S on the forward side, G on the backward side (alone in their open lists: key 0)
    g[s] = 0.0
    par[s] = -1
    st[s] = opened
    sift_up(kf, nf, pos, 0, 0, 0.0, s)
    size_f = 1
    size_b = 0
    generated = 1
    if bidirectional:
        g[n + goal] = 0.0
        par[n + goal] = -1
        st[n + goal] = opened
        sift_up(kb, nb, pos, n, 0, 0.0, goal)
        size_b = 1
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
            u, size_f = pop(kf, nf, pos, 0, size_f)
            me = 0                         # offset of this side's entries, ot: the other side's
            ot = n
            sign = 1
            w = 0                          # this side's row of ways
        else:
            if size_b == 0:
                break
            top_b = kb[0]
            u, size_b = pop(kb, nb, pos, n, size_b)
            me = n
            ot = 0
            sign = -1
            w = 1
        st[me + u] = closed                # (no stale entries: decrease-key keeps one per node)
        if bidirectional:
            side = 1 - side
        if balanced and best <= top_f + top_b:
            break          # the bidirectional bound: no cheaper connection can exist
        expanded += 1
        if not bidirectional:
            if u == goal:
                best = g[u]
                meet_u = u
                meet_v = u
                break
        elif st[ot + u] == closed and not exact:
            if g[u] + g[n + u] < best:     # popped a node the other side has closed: they meet
                best = g[u] + g[n + u]
                meet_u = u
                meet_v = u
            break
        # this side's base heuristic H, through the meeting node: ways[w] = (target x, y, M x, y,
        # the side's progress at M, H(M, target), root x, y); progress -1: no way-point
        tx, ty, mx, my = ways[w, 0], ways[w, 1], ways[w, 2], ways[w, 3]
        pm, rm, rx, ry = ways[w, 4], ways[w, 5], ways[w, 6], ways[w, 7]
        gu = g[me + u]
        ux = float(u % wp)
        uy = float(u // wp)
        met = False
        bits = masks[me + u]
        # skip the moves dominated by the parent's own (see _dominance_table): they cannot lower G
        p = par[me + u]
        if p >= 0:
            ex = sign * (u % wp - p % wp)
            ey = sign * (u // wp - p // wp)
            if -2 <= ex <= 2 and -2 <= ey <= 2:          # entered by a move (not a jump link)
                kp = _MOVE_AT[(ey + 2) * 5 + ex + 2]
                pbits = masks[me + p]
                bits &= ~(_DOM_BYTES[kp, 0, pbits & np.uint32(255)]
                          | _DOM_BYTES[kp, 1, (pbits >> np.uint32(8)) & np.uint32(255)]
                          | _DOM_BYTES[kp, 2, (pbits >> np.uint32(16)) & np.uint32(255)]
                          | _DOM_BYTES[kp, 3, 0])
        # the jump links leaving u (§2.1.2; sorted by source, so a binary search finds them)
        li = 0
        hi = nlinks
        while li < hi:
            mid = (li + hi) >> 1
            if links[mid, 0] < u:
                li = mid + 1
            else:
                hi = mid
        lend = li
        while lend < nlinks and links[lend, 0] == u:
            lend += 1
        while bits or li < lend:
            if bits:
                k = trailing_zeros(bits)       # the next legal move
                bits &= bits - np.uint32(1)
                v = u + sign * offs[k]
                ng = gu + costs[k]
                x = ux + sign * mvx[k]
                y = uy + sign * mvy[k]
            else:
                v = links[li, 1]               # a jump link: a straight step along an open stretch
                ng = gu + link_cost[li]
                li += 1
                x = float(v % wp)
                y = float(v // wp)
            sv = st[ot + v] if bidirectional else 0
            if bidirectional and sv >= opened:
                if not exact and sv == closed:
                    # fast mode: the first meeting; keep the best link of this expansion
                    if ng + g[ot + v] < best:
                        best = ng + g[ot + v]
                        meet_u, meet_v = _forward_first(forward, u, v)
                    met = True
                    continue
                if not exact and ng + g[ot + v] < best:
                    # a link to a node the other side has only opened: not a meeting yet, but the
                    # cheapest such link joins the path if it beats the meeting's own
                    best = ng + g[ot + v]
                    meet_u, meet_v = _forward_first(forward, u, v)
            sm = st[me + v]
            if sm == closed:
                continue
            if sm != opened or ng < g[me + v]:
                fresh = sm != opened           # not on this side's open list yet (else: decrease-key)
                g[me + v] = ng
                par[me + v] = u
                st[me + v] = opened
                if exact and bidirectional and sv >= opened and ng + g[ot + v] < best:
                    best = ng + g[ot + v]                # a connection through v (exact mode's μ)
                    meet_u = v
                    meet_v = v
                if not fresh:
                    # decrease-key: H_i depends on the node alone, so its cached value holds
                    key = ng + hb[me + v] - TIE_EPS * ng
                    if forward:
                        sift_up(kf, nf, pos, 0, pos[v], key, v)
                    else:
                        sift_up(kb, nb, pos, n, pos[n + v], key, v)
                    generated += 1
                    continue
                # the piecewise evaluation F = G + H_i (Eq. 1, 6, 7), computed once per node and side
                if balanced:
                    # exact mode: the average potential (h(n, target) - h(n, root)) / 2 of each
                    # side; the two sides' keys sum to a lower bound on any S-G path between them
                    hv = 0.5 * (_norm(kind, x - tx, y - ty) - _norm(kind, x - rx, y - ry))
                else:
                    t = ((x - sx) * lx + (y - sy) * ly) * inv_l2      # foot of n on S→G (Eq. 4)
                    hv = _norm(kind, x - tx, y - ty)
                    if guide > 0.0 and (t if forward else 1.0 - t) < pm:
                        # guided by M: the detour by way of M, h(n, M) + h(M, T) - h(n, T) >= 0,
                        # added with the weight λ (1: head for M first; 0: straight for T)
                        hv += guide * (_norm(kind, x - mx, y - my) + rm - hv)
                    j = 1                      # the interval i of n: first j with ivt[j] > t
                    hi = nseg
                    while j < hi:              # (binary search: a maze line has many intervals)
                        mid = (j + hi) >> 1
                        if ivt[mid] <= t:
                            j = mid + 1
                        else:
                            hi = mid
                    hv *= ivw[j - 1]                               # the interval's adaptive weight
                    if beta > 0.0:
                        # d_n, the distance to the interval's segment (Eq. 4)
                        d = point_segment_distance(x, y, iv[j - 1, 0], iv[j - 1, 1], iv[j, 0], iv[j, 1])
                        eps = iveps[j - 1]
                        if d - eps >= dspan:
                            hv += beta * cap_exp        # beyond d_cap the penalty is a constant
                        elif d > eps:
                            hv += beta * (np.exp(d - eps) - 1.0)        # penalty term C_i (Eq. 5)
                hb[me + v] = hv
                key = ng + hv - TIE_EPS * ng
                if forward:
                    size_f += 1
                    sift_up(kf, nf, pos, 0, size_f - 1, key, v)
                else:
                    size_b += 1
                    sift_up(kb, nb, pos, n, size_b - 1, key, v)
                generated += 1
        if met:
            break
    return best, expanded, generated, meet_u, meet_v


_NO_LINKS = (np.empty((0, 2), np.int64), np.empty(0, np.float64))


@njit(cache=True)
def _join(par: np.ndarray, n: int, meet_u: int, meet_v: int, bidirectional: bool, wp: int,
          pad: int) -> np.ndarray:
    """The path S … meet_u (forward parents ``par[:n]``), then meet_v … G (backward parents
    ``par[n:]``), as ``(N, 2)`` cells. Compiled (one call a query)."""
    head = trace_path(par[:n], meet_u, wp, pad)
    if not bidirectional:
        return head
    tail = trace_path(par[n:], meet_v, wp, pad)[::-1]        # meet_v first, G last
    skip = 1 if meet_u == meet_v else 0
    path = np.empty((head.shape[0] + tail.shape[0] - skip, 2), np.int64)
    path[:head.shape[0]] = head
    path[head.shape[0]:] = tail[skip:]
    return path


# ----------------------------------------------------------------------------- per-grid state
class _GridState:
    """What BJA* keeps per grid (cached weakly on the :class:`GridMap`; queries on a grid hold its
    workspace's lock): the legality masks on the padded flat grid per neighbourhood, and the
    search buffers of both sides (one :class:`SearchSide` of ``2n`` entries, forward then backward,
    and the two open lists)."""

    def __init__(self, grid: GridMap, ws: Workspace) -> None:
        self.grid = weakref.ref(grid)
        self.ws = ws
        self.offs = (MOVES_24[:, 1] * ws.wp + MOVES_24[:, 0]).astype(np.int64)   # flat move offsets
        self.buffers = SearchSide(2 * ws.n)
        self.pos = np.empty(2 * ws.n, np.int32)           # each open node's slot in its open list
        self.h = np.empty(2 * ws.n, np.float64)           # each generated node's H_i (valid with its stamp)
        self.open_lists = (heap4_new(16), heap4_new(16))
        self._masks: dict[tuple[int, bool], np.ndarray] = {}

    def masks(self, neighbourhood: int, double_moves: bool) -> np.ndarray:
        """Forward then backward legality masks (``2n`` entries): forward bit k of u =
        :func:`move_masks` (move k from u legal); backward bit k of u = move k into u legal (forward
        bit k of ``u - offs[k]``). Padding cells have no legal move. Without ``double_moves`` the
        bits of the moves (±2, 0), (0, ±2), (±2, ±2) are cleared (see :data:`DOUBLE_MOVES`)."""
        key = (neighbourhood, bool(double_moves))
        if key not in self._masks:
            grid, ws = self.grid(), self.ws
            h, w = grid.height, grid.width
            fwd = np.zeros((ws.hp, ws.wp), np.uint32)
            fwd[PAD:PAD + h, PAD:PAD + w] = move_masks(grid.blocked, neighbourhood).reshape(h, w)
            if not double_moves:
                fwd &= ~DOUBLE_MOVES
            bwd = np.zeros_like(fwd)
            for k, (dx, dy) in enumerate(MOVES_24.tolist()[:neighbourhood]):
                src = fwd[PAD - dy:PAD - dy + h, PAD - dx:PAD - dx + w]       # the move's sources
                bwd[PAD:PAD + h, PAD:PAD + w] |= src & np.uint32(1 << k)
            self._masks[key] = np.concatenate([fwd.ravel(), bwd.ravel()])
        return self._masks[key]

    def heaps(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Forward and backward open lists, ``n + 1`` entries each: indexed heaps with decrease-key
        hold every open node once, so they never overflow."""
        need = self.ws.n + 1
        if self.open_lists[0][0].shape[0] < need:
            self.open_lists = (heap4_new(need), heap4_new(need))
        (kf, nf), (kb, nb) = self.open_lists
        return kf, nf, kb, nb


_STATES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
register_cache(lambda grid: _STATES.pop(grid, None))


def _state(grid: GridMap) -> _GridState:
    st = _STATES.get(grid)
    if st is None:
        st = _STATES[grid] = _GridState(grid, workspace(grid))
    return st


# ----------------------------------------------------------------------------- way-points
def _guidance(s: tuple[int, int], g: tuple[int, int], meeting: tuple[int, int] | None,
              kind: int) -> tuple[list[list[float]], list[list[tuple[int, int]]]]:
    """Each side's base-heuristic way-points (root, M, target — or root, target without M), and its
    row of the kernel's ``ways`` (padded coordinates): target, M, the side's progress at M (``t``
    on S→G forward, ``1 - t`` backward; -1 without M), H(M, target), root. Plain Python: a few
    floats."""
    rows, sides = [], []
    t_m = _progress([meeting], s, g)[0] if meeting is not None else 0.0
    for root, target, p_m in ((s, g, t_m), (g, s, 1.0 - t_m)):
        tx, ty, rx, ry = target[0] + PAD, target[1] + PAD, root[0] + PAD, root[1] + PAD
        if meeting is None or meeting == root or meeting == target:
            sides.append([root, target])
            rows.append([tx, ty, 0.0, 0.0, -1.0, 0.0, rx, ry])
            continue
        sides.append([root, meeting, target])
        rem = _norm(kind, float(meeting[0] - target[0]), float(meeting[1] - target[1]))
        rows.append([tx, ty, meeting[0] + PAD, meeting[1] + PAD, p_m, rem, rx, ry])
    return rows, sides


def _progress(cells, start: tuple[int, int], goal: tuple[int, int]) -> list[float]:
    """Projection parameter t of each cell on S→G (0 at S, 1 at G); plain Python for a few points."""
    dx, dy = goal[0] - start[0], goal[1] - start[1]
    l2 = dx * dx + dy * dy
    if l2 == 0:
        return [0.0] * len(cells)
    return [((x - start[0]) * dx + (y - start[1]) * dy) / l2 for x, y in cells]


@njit(cache=True)
def _intervals(sx: int, sy: int, gx: int, gy: int, jumps: np.ndarray, flanks: np.ndarray, d1: np.ndarray,
               epsilon: float, weight: float, dense_weight: float, pad: int):
    """The piecewise intervals (S, J1, …, Jk, G): end points (cells, and shifted by ``pad`` for the
    search's padded grid), their progress t on S→G, each interval's safety band — ε widened by half
    the longest blocked run (d1) the line crosses inside the interval, so the detour around an
    obstacle on the line is not penalised while the open stretches keep the tight band ε — and its
    adaptive weight: ``weight`` where the interval's stretch of S→G is free, ``dense_weight`` where
    the line crosses an obstacle inside it (its band was widened). Compiled (one call a query)."""
    k = jumps.shape[0]
    pts = np.empty((k + 2, 2), np.float64)
    m = 0
    pts[0, 0] = sx
    pts[0, 1] = sy
    m = 1
    for i in range(k):
        x = jumps[i, 0]
        y = jumps[i, 1]
        if (x == sx and y == sy) or (x == gx and y == gy):
            continue
        pts[m, 0] = x
        pts[m, 1] = y
        m += 1
    pts[m, 0] = gx
    pts[m, 1] = gy
    m += 1
    dx = float(gx - sx)
    dy = float(gy - sy)
    l2 = dx * dx + dy * dy
    inv = 1.0 / l2 if l2 > 0.0 else 0.0
    ivt = np.empty(m, np.float64)
    for i in range(m):
        ivt[i] = ((pts[i, 0] - sx) * dx + (pts[i, 1] - sy) * dy) * inv
    iveps = np.full(m - 1, epsilon)
    for r in range(d1.shape[0]):
        mx = 0.5 * (flanks[r, 0, 0] + flanks[r, 1, 0])
        my = 0.5 * (flanks[r, 0, 1] + flanks[r, 1, 1])
        t = ((mx - sx) * dx + (my - sy) * dy) * inv
        i = 0                                   # the run's interval: last i with ivt[i] <= t
        while i + 1 < m - 1 and ivt[i + 1] <= t:
            i += 1
        iveps[i] = max(iveps[i], epsilon + 0.5 * d1[r])
    cells = np.empty((m, 2), np.int64)
    padded = np.empty((m, 2), np.float64)
    for i in range(m):
        for c in range(2):
            cells[i, c] = int(pts[i, c])
            padded[i, c] = pts[i, c] + pad
    ivw = np.empty(m - 1, np.float64)
    for i in range(m - 1):
        ivw[i] = dense_weight if iveps[i] > epsilon else weight
    return cells, padded, ivt, iveps, ivw


_NO_JUMPS = np.empty((0, 2), np.int64)
_NO_FLANKS = np.empty((0, 2, 2), np.int64)
_NO_D1 = np.empty(0, np.float64)


# ----------------------------------------------------------------------------- public API
_CHECKED: dict[tuple, dict[str, Any]] = {}


def _checked_options(name: str, options: dict[str, Any]) -> dict[str, Any]:
    """:func:`_check_options`, remembered for option sets seen before (a query then pays a dict
    look-up, not the checks). The returned dict is shared: read it, never change it."""
    try:
        key = (name, *sorted((k, type(v).__name__, v) for k, v in options.items()))   # True != 1 here
        hash(key)
    except TypeError:                                    # an unhashable value: check it every time
        return _check_options(name, options)
    opt = _CHECKED.get(key)
    if opt is None:
        opt = _check_options(name, options)
        if len(_CHECKED) < 1024:
            _CHECKED[key] = opt
    return opt


def _check_options(name: str, options: dict[str, Any]) -> dict[str, Any]:
    unknown = sorted(set(options) - set(OPTIONS))
    if unknown:
        raise ValueError(f"{name}: unknown option(s) {unknown}; valid options are {list(OPTIONS)}")
    opt = {"jump_points": True, "bidirectional": True, "neighbourhood": 24, "mode": "fast",
           "heuristic": None, "weight": DEFAULT_WEIGHT, "beta": DEFAULT_BETA, "epsilon": DEFAULT_EPSILON,
           "d_cap": DEFAULT_D_CAP,
           "jump_threshold": 3, "meeting_step": 10, "meeting_weight": DEFAULT_MEETING_WEIGHT,
           "alternation": DEFAULT_ALTERNATION, "double_moves": True, "jump_links": True,
           "dense_weight": DEFAULT_DENSE_WEIGHT, "straighten": True,
           "record_expanded": False}
    opt.update(options)
    for key in ("jump_points", "bidirectional", "double_moves", "jump_links", "straighten",
                "record_expanded"):
        if not isinstance(opt[key], (bool, np.bool_)):
            raise ValueError(f"{name}: option {key} must be True or False, got {opt[key]!r}")
    if opt["neighbourhood"] not in (8, 24) or isinstance(opt["neighbourhood"], bool):
        raise ValueError(f"{name}: option neighbourhood must be 8 or 24, got {opt['neighbourhood']!r}")
    if opt["mode"] not in MODES:
        raise ValueError(f"{name}: option mode must be one of {MODES}, got {opt['mode']!r}")
    if opt["alternation"] not in ALTERNATIONS:
        raise ValueError(f"{name}: option alternation must be one of {ALTERNATIONS}, "
                         f"got {opt['alternation']!r}")
    hname = opt["heuristic"]
    if hname is not None and (not isinstance(hname, str) or hname not in HEURISTICS):
        raise ValueError(f"{name}: option heuristic must be one of {sorted(HEURISTICS)}, "
                         f"got {opt['heuristic']!r}")
    admissible = {None, "nbh", "euclidean"} | ({"octile"} if opt["neighbourhood"] == 8 else set())
    if opt["mode"] == "exact" and opt["heuristic"] not in admissible:
        raise ValueError(f"{name}: mode='exact' needs an admissible heuristic "
                         f"({sorted(h for h in admissible if h)}), got heuristic={opt['heuristic']!r}")
    if opt["mode"] == "exact" and opt["weight"] != 1.0 and "weight" in options:
        raise ValueError(f"{name}: mode='exact' needs weight=1 (an inflated heuristic is not admissible)")
    if opt["mode"] == "exact" and opt["dense_weight"] not in (None, 1, 1.0) and "dense_weight" in options:
        raise ValueError(f"{name}: mode='exact' needs dense_weight=1 (an inflated heuristic is not "
                         "admissible)")
    for key in ("weight", "beta", "epsilon", "d_cap", "meeting_weight") + (
            ("dense_weight",) if opt["dense_weight"] is not None else ()):
        val = opt[key]
        if isinstance(val, bool) or not isinstance(val, (int, float, np.floating, np.integer)) \
                or not np.isfinite(val) or val < 0:
            raise ValueError(f"{name}: option {key} must be a finite number >= 0, got {val!r}")
    for key in ("jump_threshold", "meeting_step"):
        number(f"{name}: option {key}", opt[key], lo=1, integer=True)
    if not 0 <= opt["meeting_weight"] <= 1:
        raise ValueError(f"{name}: option meeting_weight must be in [0, 1], got {opt['meeting_weight']!r}")
    if opt["d_cap"] < opt["epsilon"]:
        raise ValueError(f"{name}: option d_cap ({opt['d_cap']}) must be >= epsilon ({opt['epsilon']})")
    return opt


def bja_star(grid: GridMap | np.ndarray, start: tuple[int, int], goal: tuple[int, int],
             **options: Any) -> PlanResult:
    """BJA* (paper §2.1) from ``start`` to ``goal`` (cells ``(x, y)``).

    Options (each improvement is a switch; unknown options raise ``ValueError``):

    * ``jump_points=True`` — jump points on S→G split it into the piecewise intervals (§2.1.2);
    * ``bidirectional=True`` — forward and backward search by way of the meeting node (§2.1.3);
    * ``neighbourhood=24`` — 24 (with the open-area rule) or 8 (§2.1.1);
    * ``mode="fast"`` — stop at the first meeting (the paper); ``"exact"``: optimal for the
      neighbourhood (admissible keys, bidirectional bound);
    * ``heuristic=None`` — base H of the fast mode: ``"nbh"`` (default; the neighbourhood's
      free-space cost), ``"octile"``, ``"euclidean"`` (Eq. 3), ``"manhattan"`` (Eq. 2);
    * ``beta``, ``epsilon``, ``d_cap`` — penalty term ``C_i = β·(exp(min(d_n − ε_i, d_cap − ε)) − 1)``
      for ``d_n > ε_i`` (Eq. 5), ``ε_i`` = ``epsilon`` widened by half the thickest obstacle run in
      interval i; ``beta=0`` switches it off;
    * ``weight=1.1`` — the adaptive weight w_i on H in the fast mode (the paper's "adaptive
      weights", never defined; 1 = none, > 1 greedier); ``dense_weight=None`` — w_i in the
      intervals where S→G crosses an obstacle (None: ``weight`` everywhere);
    * ``meeting_weight=0`` — λ, how strongly M guides each side (1 = head for M first);
    * ``jump_threshold=3`` — cells a free stretch of S→G must span to get a jump point;
    * ``meeting_step=10`` — the step m of the meeting-node search (Fig. 4);
    * ``alternation="strict"`` — one expansion per side in turn, or ``"cardinality"`` (the side
      with the smaller open list expands);
    * ``double_moves=True`` — ``False`` drops the moves (±2, 0), (0, ±2), (±2, ±2), which two inner
      moves replace at the same cost (same optimum, cheaper expansions, more of them);
    * ``jump_links=True`` — in the fast mode with jump points, relax the jump links (straight legal
      steps from each open stretch's ends to its jump point, §2.1.2) like moves; the exact mode
      never does (it is optimal for the neighbourhood alone).

    ``result.info`` holds ``jump_points`` (k×2), ``jump_links`` (L×4, fast mode),
    ``meeting_node``, ``intervals`` (``points`` S, J1…G
    and their bands ``epsilon``; ``heuristic_forward``/``_backward`` the way-points of each side's
    H), ``cost``, ``meet`` (the joining link), ``mode`` and the full ``jump_selection`` /
    ``meeting`` records.
    """
    return _bja(grid, start, goal, "bja_star", options)


#: the switches of each component of §3.1.3's ablation: the "jump-point optimisation search"
#: (the 24-neighbourhood of §2.1.1, the jump points of §2.1.2 with the piecewise evaluation
#: function of §2.1.4 on their intervals — penalty term and adaptive weight — and the key-node
#: straightening) and the "bidirectional search" (§2.1.3, the meeting node)
JUMP_POINT_COMPONENT = {"jump_points": True, "neighbourhood": 24, "straighten": True}
BIDIRECTIONAL_COMPONENT = {"bidirectional": True}


def bja_star_1(grid: GridMap | np.ndarray, start: tuple[int, int], goal: tuple[int, int],
               **options: Any) -> PlanResult:
    """BJA*-1, the paper's first ablation: the jump-point optimisation search only — the
    24-neighbourhood, jump points and key-node straightening, searched from S alone (no meeting
    node)."""
    return _ablation(grid, start, goal, "bja_star_1", options, **JUMP_POINT_COMPONENT, bidirectional=False)


def bja_star_2(grid: GridMap | np.ndarray, start: tuple[int, int], goal: tuple[int, int],
               **options: Any) -> PlanResult:
    """BJA*-2, the paper's second ablation: the bidirectional search with the meeting node only —
    on the traditional 8-neighbourhood with the plain evaluation function ``F = G + H`` (Eq. 1: no
    penalty term, no weight), without jump points or straightening."""
    return _ablation(grid, start, goal, "bja_star_2", options, **BIDIRECTIONAL_COMPONENT,
                     jump_points=False, neighbourhood=8, straighten=False, weight=1.0, beta=0.0)


def _ablation(grid, start, goal, name: str, options: dict[str, Any], **fixed: Any) -> PlanResult:
    for key, val in fixed.items():
        if key in options and options[key] != val:
            raise ValueError(f"{name} fixes {key}={val}; use bja_star to change it")
    return _bja(grid, start, goal, name, {**options, **fixed})


def _bja(grid: GridMap | np.ndarray, start, goal, name: str, options: dict[str, Any]) -> PlanResult:
    opt = _checked_options(name, options)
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
    if not reachable(grid, s, g):          # S and G in different free regions: no search at all
        info = {"mode": opt["mode"], "jump_points": _NO_JUMPS, "meeting_node": None, "jump_selection": None,
                "meeting": None}
        return PlanResult.failure(unreachable_reason(s, g), method=name, time_s=time.perf_counter() - t0,
                                  info=info)
    # §2.1.2 jump points and §2.1.3 meeting node (computed in both modes so they can be plotted)
    selection: JumpPointSelection | None = None
    if opt["jump_points"]:
        selection = select_jump_points(blocked, s, g, int(opt["jump_threshold"]))
    meeting: MeetingNode | None = None
    if bidirectional:
        meeting = find_meeting_node(blocked, s, g, int(opt["meeting_step"]))
    info: dict[str, Any] = {
        "mode": opt["mode"], "jump_points": _NO_JUMPS if selection is None else selection.jump_points,
        "meeting_node": meeting.cell if meeting else None, "jump_selection": selection,
        "meeting": meeting, "heuristic": hname, "beta": beta, "epsilon": float(opt["epsilon"]),
        "d_cap": float(opt["d_cap"]), "neighbourhood": nbh, "bidirectional": bidirectional,
        "weight": weight, "meeting_weight": 0.0 if exact else float(opt["meeting_weight"]),
    }
    if s == g:
        info.update(cost=0.0, intervals={"forward": np.array([s], np.int64)}, meet=(s, s))
        return PlanResult(True, np.array([s], np.int64), 1, 1, time.perf_counter() - t0, "ok", name, info)
    # §2.1.4 the base heuristic H leads each side to its target through the meeting node
    rows, (fpts, bpts) = _guidance(s, g, meeting.cell if bidirectional and not exact else None, kind)
    # ... and the piecewise intervals (S, J1, ..., Jk, G) carry the penalty term, each with its band
    jp, flanks, d1 = (_NO_JUMPS, _NO_FLANKS, _NO_D1) if selection is None else (
        selection.jump_points, selection.flanks, selection.d1)
    dense = weight if opt["dense_weight"] is None or exact else float(opt["dense_weight"])
    points, iv, ivt, iveps, ivw = _intervals(s[0], s[1], g[0], g[1], jp, flanks, d1, float(opt["epsilon"]),
                                             weight, dense, PAD)
    info["intervals"] = {"points": points, "epsilon": iveps,
                         "heuristic_forward": np.array(fpts, np.int64)}
    if bidirectional:
        info["intervals"]["heuristic_backward"] = np.array(bpts, np.int64)
    # §2.1.1 move legality (cached per grid); the search runs on the workspace's padded flat grid,
    # so every point it measures against is shifted by the padding
    state = _state(grid)
    ws = state.ws
    masks = state.masks(nbh, opt["double_moves"])
    ways = np.array(rows)
    # §2.1.2 the jump links along the open stretches of S→G (the fast mode's; the exact mode stays
    # optimal for the neighbourhood alone)
    links, link_cost = _NO_LINKS
    if selection is not None and opt["jump_links"] and not exact:
        info["jump_links"], links, link_cost = jump_link_table(blocked, selection, ws.wp, PAD)
    with ws.lock:
        buf = state.buffers
        gen = buf.next_gen()
        kf, nf, kb, nb = state.heaps()
        cost, expanded, generated, meet_u, meet_v = _search(
            masks, ws.n, ws.wp, state.offs, _MOVES_X, _MOVES_Y, _COSTS_24, ws.index(s), ws.index(g),
            bidirectional, exact, kind, ways, iv, ivt, iveps, ivw, float(opt["meeting_weight"]), beta,
            float(opt["d_cap"]) - float(opt["epsilon"]),
            ALTERNATIONS.index(opt["alternation"]), links, link_cost, buf.g, buf.parent, buf.stamp,
            state.pos, state.h, gen, kf, nf, kb, nb)
        path = _join(buf.parent, ws.n, meet_u, meet_v, bidirectional, ws.wp, PAD) if meet_u >= 0 else None
        if opt["record_expanded"]:
            # the nodes each side closed (for the figures of the search): stamp gen + 1
            info["expanded_forward"] = ws.cells(np.flatnonzero(buf.stamp[:ws.n] == gen + 1))
            if bidirectional:
                info["expanded_backward"] = ws.cells(np.flatnonzero(buf.stamp[ws.n:] == gen + 1))
    dt = time.perf_counter() - t0
    if path is None:
        return PlanResult.failure(f"no path from {s} to {g}: the goal is not reachable", method=name,
                                  expanded=int(expanded), generated=int(generated), time_s=dt, info=info)
    wp = ws.wp
    info.update(cost=float(cost), meet=((meet_u % wp - PAD, meet_u // wp - PAD), (meet_v % wp - PAD,
                                                                                   meet_v // wp - PAD)))
    if not exact and opt["straighten"]:
        # §2.1.2 "focus only on the key nodes": the near-straight runs of the search's path become
        # their chords (valid by the same rule, never longer; planners.search.straighten)
        info["search_path"] = path
        path = straighten(blocked, path)
        dt = time.perf_counter() - t0
    result = PlanResult(True, path, int(expanded), int(generated), dt, "ok", name, info)
    if not exact:
        # a fast-mode link may have been recorded before one of its ends found a cheaper parent:
        # the path is then cheaper than the link's recorded cost; report the path's own
        info["cost"] = float(result.length)
    return result
