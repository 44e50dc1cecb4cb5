"""Path post-processing (paper §2.3 and §3.1.2, Fig. 10, Table 2).

Three stages turn a planner's cell path into a reference path a car can drive:

1. **Key nodes** — the turning points of the cell path (collinear runs collapse to their ends).
2. **Redundant nodes removed** — greedy line of sight over the key nodes: from each kept node,
   jump to the farthest later key node it can see. A shortcut is legal under the one validity rule
   (:func:`planners.geometry.segment_is_free`, optionally against ``grid.inflated(clearance)``) and,
   when ``clearance > 0``, only if the whole segment keeps at least ``clearance`` metres from every
   blocked cell (exact segment-to-square distance). The planner's own steps are always allowed, so
   the result still passes :func:`planners.geometry.validate_path`.
3. **Bézier corner smoothing** — every interior corner ``V`` is replaced by a cubic Bézier curve
   (paper Eq. 14, the form ``B3(t) = (1-t)³P0 + 3(1-t)²t P1 + 3(1-t)t² P2 + t³P3``) from
   ``P0 = V - d·u_in`` to ``P3 = V + d·u_out``, with the inner control points on the two legs,
   ``P1 = V - (1-c)·d·u_in`` and ``P2 = V + (1-c)·d·u_out``. The curve is tangent to both legs, lies in
   the triangle ``P0 V P3`` and is never longer than the corner it replaces. ``handle="arc"``
   (default) takes ``c = 4/3·tan(θ/4)/tan(θ/2)`` for a deflection ``θ``: the curve then follows a
   circular arc closely, which needs the shortest legs for a given curvature limit;
   ``handle="g2"`` takes ``c = 1`` (``P1 = P2 = V``): zero curvature at both joints, so curvature is
   continuous along the whole path, at the price of a higher peak and longer legs.

   Per corner the cut ``d`` must satisfy the bicycle model's curvature limit
   ``κ ≤ κ_max = tan(δ_max)/L`` (:attr:`planners.vehicle.VehicleParams.max_curvature`; curvature of
   this curve scales as ``1/d``, so this is ``d ≥ d_min(θ)``), fit on its legs beside its
   neighbours' cuts, and keep every sampled point at least ``clearance`` metres from the
   obstacles (exact point-to-square distance, pre-screened with ``grid.clearance``) — or, where
   the planner's own polyline already passes closer, at least as far as the two legs it replaces
   (smoothing never brings the path nearer an obstacle than its input). The largest
   ``d`` that does is used (a tighter corner where a wide one collides); where none does, the
   polyline corner is kept and reported in :attr:`SmoothingResult.sharp_corners`.

Distances here are metres (points in world coordinates: cell ``(x, y)`` has centre
``((x+0.5)·r, (y+0.5)·r)``), so ``clearance`` and ``max_curvature`` are in the vehicle's units.
The map border counts as an obstacle.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numba import njit

from planners.geometry import count_turns, segment_is_free, validate_path
from planners.grid import GridMap

STAGE_NAMES = ("planner", "key_nodes", "redundant_removed", "bezier")
STAGE_LABELS = {
    "planner": "planner path",
    "key_nodes": "key nodes extracted",
    "redundant_removed": "redundant nodes removed",
    "bezier": "path smoothing (cubic Bezier)",
}
HANDLES = ("arc", "g2")


# ---------------------------------------------------------------------------------------------
# exact distances to blocked cells (cells are closed squares of side `res`; outside is blocked)
# ---------------------------------------------------------------------------------------------
@njit(cache=True)
def _point_box_distance(px: float, py: float, x0: float, y0: float, x1: float, y1: float) -> float:
    dx = max(x0 - px, 0.0, px - x1)
    dy = max(y0 - py, 0.0, py - y1)
    return np.sqrt(dx * dx + dy * dy)


@njit(cache=True)
def _point_segment_distance(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> float:
    ex = bx - ax
    ey = by - ay
    ee = ex * ex + ey * ey
    t = 0.0
    if ee > 0.0:
        t = ((px - ax) * ex + (py - ay) * ey) / ee
        t = min(1.0, max(0.0, t))
    qx = ax + t * ex - px
    qy = ay + t * ey - py
    return np.sqrt(qx * qx + qy * qy)


@njit(cache=True)
def _segment_hits_box(ax: float, ay: float, bx: float, by: float,
                      x0: float, y0: float, x1: float, y1: float) -> bool:
    # Liang-Barsky clipping of the segment against the closed box
    t0 = 0.0
    t1 = 1.0
    d = (bx - ax, by - ay)
    lo = (x0 - ax, y0 - ay)
    hi = (x1 - ax, y1 - ay)
    for k in range(2):
        if d[k] == 0.0:
            if lo[k] > 0.0 or hi[k] < 0.0:
                return False
        else:
            ta = lo[k] / d[k]
            tb = hi[k] / d[k]
            if ta > tb:
                ta, tb = tb, ta
            t0 = max(t0, ta)
            t1 = min(t1, tb)
            if t0 > t1:
                return False
    return True


@njit(cache=True)
def _segment_box_distance(ax: float, ay: float, bx: float, by: float,
                          x0: float, y0: float, x1: float, y1: float) -> float:
    # disjoint convex sets: the minimum is between a vertex of one and the other set
    if _segment_hits_box(ax, ay, bx, by, x0, y0, x1, y1):
        return 0.0
    best = min(_point_box_distance(ax, ay, x0, y0, x1, y1), _point_box_distance(bx, by, x0, y0, x1, y1))
    best = min(best, _point_segment_distance(x0, y0, ax, ay, bx, by))
    best = min(best, _point_segment_distance(x1, y0, ax, ay, bx, by))
    best = min(best, _point_segment_distance(x0, y1, ax, ay, bx, by))
    best = min(best, _point_segment_distance(x1, y1, ax, ay, bx, by))
    return best


@njit(cache=True)
def _border_distance(px: float, py: float, wm: float, hm: float) -> float:
    return max(0.0, min(px, py, wm - px, hm - py))


@njit(cache=True)
def segment_obstacle_distance(blocked: np.ndarray, ax: float, ay: float, bx: float, by: float,
                              res: float, reach: float) -> float:
    """Exact distance (m) from the world segment A→B to the nearest blocked cell or the map border,
    or ``reach`` if nothing is closer than ``reach``."""
    h, w = blocked.shape
    best = min(reach, _border_distance(ax, ay, w * res, h * res), _border_distance(bx, by, w * res, h * res))
    if best <= 0.0:
        return 0.0
    xmin = min(ax, bx)
    xmax = max(ax, bx)
    c_lo = max(0, int(np.floor((xmin - reach) / res)))
    c_hi = min(w - 1, int(np.floor((xmax + reach) / res)))
    for c in range(c_lo, c_hi + 1):
        # y-extent of the segment over the x-interval of column c widened by reach
        xa = max(xmin, c * res - reach)
        xb = min(xmax, (c + 1) * res + reach)
        if bx != ax:
            ya = ay + (xa - ax) * (by - ay) / (bx - ax)
            yb = ay + (xb - ax) * (by - ay) / (bx - ax)
        else:
            ya = ay
            yb = by
        ylo = min(ya, yb)
        yhi = max(ya, yb)
        r_lo = max(0, int(np.floor((ylo - reach) / res)))
        r_hi = min(h - 1, int(np.floor((yhi + reach) / res)))
        for r in range(r_lo, r_hi + 1):
            if blocked[r, c]:
                dist = _segment_box_distance(ax, ay, bx, by, c * res, r * res, (c + 1) * res, (r + 1) * res)
                if dist < best:
                    best = dist
                    if best <= 0.0:
                        return 0.0
    return best


@njit(cache=True)
def points_obstacle_distance(blocked: np.ndarray, clearance: np.ndarray, points: np.ndarray,
                             res: float, reach: float) -> np.ndarray:
    """Exact distance (m) from each world point ``(N, 2)`` to the nearest blocked cell or the map
    border, capped at ``reach``.

    ``clearance`` is the grid's distance transform (:attr:`GridMap.clearance`): a point whose cell
    centre is far from every blocked centre is settled from it without the exact search.
    """
    h, w = blocked.shape
    n = points.shape[0]
    out = np.empty(n)
    half_diag = res * np.sqrt(0.5)
    for i in range(n):
        px = points[i, 0]
        py = points[i, 1]
        best = min(reach, _border_distance(px, py, w * res, h * res))
        c = int(np.floor(px / res))
        r = int(np.floor(py / res))
        if c < 0 or r < 0 or c >= w or r >= h:
            out[i] = 0.0
            continue
        if blocked[r, c]:
            out[i] = 0.0
            continue
        off = np.hypot(px - (c + 0.5) * res, py - (r + 0.5) * res)
        # lower bound: |p - B| >= |centre_c - centre_B| - |p - centre_c| - half diagonal of B
        if clearance[r, c] - off - half_diag >= best:
            out[i] = best
            continue
        c_lo = max(0, int(np.floor((px - best) / res)))
        c_hi = min(w - 1, int(np.floor((px + best) / res)))
        r_lo = max(0, int(np.floor((py - best) / res)))
        r_hi = min(h - 1, int(np.floor((py + best) / res)))
        for rr in range(r_lo, r_hi + 1):
            for cc in range(c_lo, c_hi + 1):
                if blocked[rr, cc]:
                    d = _point_box_distance(px, py, cc * res, rr * res, (cc + 1) * res, (rr + 1) * res)
                    if d < best:
                        best = d
        out[i] = best
    return out


# ---------------------------------------------------------------------------------------------
# stages 1 and 2: key nodes, redundant-node removal
# ---------------------------------------------------------------------------------------------
def key_nodes(path: np.ndarray) -> np.ndarray:
    """The turning points of a cell path ``(N, 2)``: start, goal and every node where the step
    direction changes (exact integer test)."""
    p = np.asarray(path, dtype=np.int64)
    if len(p) < 3:
        return p.copy()
    d = np.diff(p, axis=0)
    cross = d[:-1, 0] * d[1:, 1] - d[:-1, 1] * d[1:, 0]
    dot = d[:-1, 0] * d[1:, 0] + d[:-1, 1] * d[1:, 1]
    turn = (cross != 0) | (dot <= 0)
    keep = np.concatenate([[True], turn, [True]])
    return p[keep]


@njit(cache=True)
def _greedy_line_of_sight(mask: np.ndarray, blocked: np.ndarray, nodes: np.ndarray, res: float,
                          clearance: float) -> np.ndarray:
    n = nodes.shape[0]
    keep = np.empty(n, np.int64)
    keep[0] = 0
    k = 1
    i = 0
    while i < n - 1:
        nxt = i + 1  # the planner's own step is always legal
        for j in range(n - 1, i + 1, -1):
            x0, y0, x1, y1 = nodes[i, 0], nodes[i, 1], nodes[j, 0], nodes[j, 1]
            if not segment_is_free(mask, x0, y0, x1, y1):
                continue
            if clearance > 0.0:
                d = segment_obstacle_distance(blocked, (x0 + 0.5) * res, (y0 + 0.5) * res,
                                              (x1 + 0.5) * res, (y1 + 0.5) * res, res, clearance)
                if d < clearance:
                    continue
            nxt = j
            break
        keep[k] = nxt
        k += 1
        i = nxt
    return keep[:k]


def remove_redundant_nodes(grid: GridMap, nodes: np.ndarray, clearance: float = 0.0,
                           inflate: bool = False) -> np.ndarray:
    """Greedy line-of-sight shortcutting of a node sequence (cells ``(N, 2)``); see module doc."""
    nodes = np.ascontiguousarray(nodes, dtype=np.int64)
    if len(nodes) < 3:
        return nodes.copy()
    mask = grid.inflated(clearance) if inflate else grid.blocked
    idx = _greedy_line_of_sight(mask, grid.blocked, nodes, float(grid.resolution), float(clearance))
    return nodes[idx]


# ---------------------------------------------------------------------------------------------
# stage 3: cubic Bézier corners (Eq. 14, B3)
# ---------------------------------------------------------------------------------------------
def _bernstein3(t: np.ndarray) -> np.ndarray:
    """Cubic Bernstein basis (Eq. 14, B3) at ``t`` → ``(..., 4)``."""
    s = 1.0 - t
    return np.stack([s**3, 3 * s**2 * t, 3 * s * t**2, t**3], axis=-1)


def _bernstein3_d1(t: np.ndarray) -> np.ndarray:
    s = 1.0 - t
    return np.stack([-3 * s**2, 3 * s**2 - 6 * s * t, 6 * s * t - 3 * t**2, 3 * t**2], axis=-1)


def _bernstein3_d2(t: np.ndarray) -> np.ndarray:
    s = 1.0 - t
    return np.stack([6 * s, -12 * s + 6 * t, 6 * s - 12 * t, 6 * t], axis=-1)


def corner_controls(vertex: np.ndarray, u_in: np.ndarray, u_out: np.ndarray, d: np.ndarray,
                    c: np.ndarray) -> np.ndarray:
    """Control points ``(..., 4, 2)`` of the corner curve at ``vertex`` with cut ``d`` and handle
    fraction ``c`` (broadcast over leading dimensions)."""
    d = np.asarray(d, dtype=np.float64)[..., None]
    c = np.asarray(c, dtype=np.float64)[..., None]
    p0 = vertex - d * u_in
    p1 = vertex - (1.0 - c) * d * u_in
    p2 = vertex + (1.0 - c) * d * u_out
    p3 = vertex + d * u_out
    return np.stack([p0, p1, p2, p3], axis=-2)


def bezier_points(ctrl: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Points of cubic Bézier curves ``ctrl (..., 4, 2)`` at parameters ``t (T,)`` → ``(..., T, 2)``."""
    return np.einsum("tk,...kd->...td", _bernstein3(t), ctrl)


def bezier_curvature(ctrl: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Signed curvature ``κ = (x'y'' - y'x'') / |B'|³`` of cubic Béziers at ``t`` → ``(..., T)``."""
    d1 = np.einsum("tk,...kd->...td", _bernstein3_d1(t), ctrl)
    d2 = np.einsum("tk,...kd->...td", _bernstein3_d2(t), ctrl)
    cross = d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]
    speed = np.hypot(d1[..., 0], d1[..., 1])
    return cross / np.maximum(speed, 1e-300) ** 3


def handle_fraction(deflection: np.ndarray, handle: str) -> np.ndarray:
    """Inner-control-point fraction ``c`` per corner (see module doc)."""
    theta = np.asarray(deflection, dtype=np.float64)
    if handle == "g2":
        return np.ones_like(theta)
    half = np.tan(np.clip(theta, 1e-9, np.pi - 1e-9) / 2.0)
    return np.clip(4.0 / 3.0 * np.tan(theta / 4.0) / half, 1e-6, 1.0)


_T_PEAK = np.linspace(0.0, 1.0, 257)


def unit_peak_curvature(u_in: np.ndarray, u_out: np.ndarray, c: np.ndarray) -> np.ndarray:
    """``max_t |κ(t)|`` of the corner curve with cut ``d = 1`` (curvature scales as ``1/d``)."""
    ctrl = corner_controls(np.zeros(2), u_in, u_out, np.ones(len(u_in)), c)
    return np.abs(bezier_curvature(ctrl, _T_PEAK)).max(axis=-1)


@dataclass(frozen=True)
class Corner:
    """One interior corner of the shortcut polyline and how it was smoothed."""

    vertex: tuple[float, float]
    deflection: float
    cut: float
    status: str  # "smooth", "straight" (no turn), "sharp: curvature" or "sharp: collision"
    peak_curvature: float


def _allocate_cuts(seg_len: np.ndarray, need: np.ndarray, active: np.ndarray,
                   max_cut: float) -> np.ndarray:
    """Largest cut per corner that fits its legs beside its neighbours' minimum cuts.

    Corner ``i`` (1-based vertex index ``i``) sits between segments ``i-1`` and ``i``. Each segment
    first gives both end corners their ``need``; the slack is split between the active ends.
    """
    m = len(seg_len)  # segments; corners at vertices 1..m-1
    need_v = np.zeros(m + 1)
    act_v = np.zeros(m + 1, bool)
    need_v[1:m] = np.where(active, need, 0.0)
    act_v[1:m] = active
    ns, ne = need_v[:-1], need_v[1:]
    a_s, a_e = act_v[:-1], act_v[1:]
    slack = seg_len - ns - ne
    share = np.where(a_s & a_e, 0.5, 1.0)
    ok = slack >= 0
    total = np.maximum(ns + ne, 1e-300)
    cap_s = np.where(ok, ns + share * np.maximum(slack, 0), seg_len * ns / total)
    cap_e = np.where(ok, ne + share * np.maximum(slack, 0), seg_len * ne / total)
    cap = np.minimum(cap_e[:-1], cap_s[1:])  # corner i: end of segment i-1, start of segment i
    return np.minimum(cap, max_cut)


@dataclass
class Stage:
    """One post-processing stage: its way-points (world metres), length (m), turns and time."""

    name: str
    points: np.ndarray
    length: float
    turns: int
    time_s: float
    cells: np.ndarray | None = None

    @property
    def label(self) -> str:
        return STAGE_LABELS.get(self.name, self.name)

    def to_dict(self, with_points: bool = False) -> dict[str, Any]:
        out: dict[str, Any] = {"stage": self.name, "label": self.label, "length_m": self.length,
                               "turns": self.turns, "points": int(len(self.points)),
                               "time_s": self.time_s}
        if with_points:
            out["path"] = self.points.tolist()
        return out


@dataclass
class SmoothingResult:
    """Every post-processing stage and the final reference path.

    ``path`` is the dense smoothed polyline in world metres (spacing ≤ ``step``) for the env and
    the DWA; ``curvature`` its signed curvature per point (1/m; 0 on straights, and at sharp
    corners, which are listed in ``sharp_corners``); ``min_clearance`` the smallest distance
    (m) from ``path`` to an obstacle (capped at ``max(2·clearance, 2·resolution)``).
    """

    stages: dict[str, Stage]
    path: np.ndarray
    curvature: np.ndarray
    corners: list[Corner]
    clearance: float
    max_curvature: float | None
    min_clearance: float
    method: str = "planner"
    options: dict[str, Any] = field(default_factory=dict)

    @property
    def sharp_corners(self) -> list[Corner]:
        return [c for c in self.corners if c.status.startswith("sharp")]

    @property
    def length(self) -> float:
        return self.stages["bezier"].length

    @property
    def time_s(self) -> float:
        """Post-processing time (all stages after the planner)."""
        return sum(s.time_s for k, s in self.stages.items() if k != "planner")

    def table(self, title: str | None = None) -> str:
        """The paper's Table 2 layout: one row per stage with length, turns, nodes and time."""
        from planners.tables import format_rows

        rows = []
        total = 0.0
        for st in self.stages.values():
            total += st.time_s
            label = self.method if st.name == "planner" else st.label
            rows.append([label, f"{st.length:.3f}", str(st.turns), str(len(st.points)),
                         f"{st.time_s * 1e3:.3f}", f"{total * 1e3:.3f}"])
        header = ["Stage", "Length (m)", "Turns", "Points", "Stage time (ms)", "Total time (ms)"]
        title = title or f"Table 2: post-processing of the {self.method} path"
        return format_rows(title, header, rows)

    def to_dict(self, with_points: bool = False) -> dict[str, Any]:
        out = {
            "method": self.method,
            "clearance_m": self.clearance,
            "max_curvature": self.max_curvature,
            "min_clearance_m": self.min_clearance,
            "sharp_corners": [list(c.vertex) for c in self.sharp_corners],
            "options": self.options,
            "stages": [s.to_dict(with_points) for s in self.stages.values()],
        }
        if with_points:
            out["path"] = self.path.tolist()
        return out


def _smooth_turns(corners: list[Corner], straight_gap: np.ndarray, signs: np.ndarray) -> int:
    """Turns of the smoothed path: continuous steering manoeuvres. Corners joined without a
    straight piece between them and turning the same way count as one turn."""
    turning = np.array([c.status != "straight" for c in corners], bool)
    if not turning.any():
        return 0
    idx = np.flatnonzero(turning)
    # corners i and i + 1 are joined by segment i + 1
    merged = (idx[1:] == idx[:-1] + 1) & (straight_gap[idx[1:]] <= 1e-9) & (signs[idx[1:]] == signs[idx[:-1]])
    return int(len(idx) - np.count_nonzero(merged))


def _leg_distance(blocked: np.ndarray, a: np.ndarray, b: np.ndarray, res: float, reach: float) -> float:
    return float(segment_obstacle_distance(blocked, float(a[0]), float(a[1]), float(b[0]), float(b[1]),
                                           res, reach))


def smooth_corners(grid: GridMap, vertices: np.ndarray, clearance: float = 0.0,
                   max_curvature: float | None = None, handle: str = "arc",
                   step: float | None = None, max_cut: float | None = None,
                   ) -> tuple[np.ndarray, np.ndarray, list[Corner], int]:
    """Stage 3 on a world polyline ``vertices (N, 2)`` (metres).

    Returns ``(path, curvature, corners, turns)``: the dense smoothed polyline, its signed
    curvature per point, the per-corner record and the number of turns.
    """
    res = float(grid.resolution)
    step = res / 10.0 if step is None else float(step)
    v = np.asarray(vertices, dtype=np.float64)
    if len(v) < 2:
        return v.copy(), np.zeros(len(v)), [], 0
    seg = np.diff(v, axis=0)
    seg_len = np.hypot(seg[:, 0], seg[:, 1])
    u = seg / seg_len[:, None]
    n_c = len(v) - 2
    u_in, u_out = u[:-1], u[1:]
    cos_t = np.clip(np.sum(u_in * u_out, axis=1), -1.0, 1.0)
    deflection = np.arccos(cos_t)
    signs = np.sign(u_in[:, 0] * u_out[:, 1] - u_in[:, 1] * u_out[:, 0])
    turning = deflection > 1e-9
    c = handle_fraction(deflection, handle)
    f = unit_peak_curvature(u_in, u_out, c) if n_c else np.zeros(0)
    if max_curvature is None:
        need = np.zeros(n_c)
    else:
        need = f * (1.0 + 1e-6) / max_curvature  # κ_peak = f / d <= κ_max  <=>  d >= f / κ_max
    cap_limit = np.inf if max_cut is None else float(max_cut)

    # allocate cuts; drop the worst curvature-infeasible corner until the rest fit
    active = turning.copy()
    status = np.array(["smooth" if t else "straight" for t in turning], dtype=object)
    while True:
        cap = _allocate_cuts(seg_len, need, active, cap_limit)
        bad = active & (cap < need)
        if not bad.any():
            break
        worst = np.flatnonzero(bad)[np.argmax((need / np.maximum(cap, 1e-300))[bad])]
        active[worst] = False
        status[worst] = "sharp: curvature"

    # per corner: the largest collision-free cut among a geometric ladder from cap down. Samples
    # are at most `spacing` apart along the curve, so between two samples the curve is within
    # spacing/2 of one: a sample distance >= spacing/2 proves the whole curve collision-free.
    cut = np.zeros(n_c)
    n_ladder = 10
    for i in np.flatnonzero(active):
        lo = max(need[i], cap[i] * 0.02)
        ladder = np.geomspace(cap[i], lo, n_ladder) if cap[i] > lo else np.array([cap[i]])
        m = int(np.clip(np.ceil(2.0 * cap[i] / (res / 32.0)), 16, 4096))
        margin = ladder / (m - 1)  # half the largest sample spacing (curve length <= 2d)
        reach = clearance + float(margin.max()) + 1e-9
        t = np.linspace(0.0, 1.0, m)
        ctrl = corner_controls(v[i + 1], u_in[i], u_out[i], ladder, np.full(len(ladder), c[i]))
        pts = bezier_points(ctrl, t).reshape(-1, 2)
        dist = points_obstacle_distance(grid.blocked, grid.clearance, pts, res, reach)
        # the curve keeps `clearance`, or at least as much as the two legs it replaces keep
        legs = np.array([min(_leg_distance(grid.blocked, v[i + 1] - dk * u_in[i], v[i + 1], res, reach),
                             _leg_distance(grid.blocked, v[i + 1], v[i + 1] + dk * u_out[i], res, reach))
                         for dk in ladder])
        need_clear = np.maximum(np.minimum(clearance, legs), margin)
        ok = (dist.reshape(len(ladder), m) >= need_clear[:, None]).all(axis=1)
        if ok.any():
            cut[i] = ladder[np.argmax(ok)]
        else:
            active[i] = False
            status[i] = "sharp: collision"

    # assemble the dense path: straight piece, corner curve, straight piece, ...
    cut_v = np.concatenate([[0.0], cut, [0.0]])
    pieces: list[np.ndarray] = []
    kappa: list[np.ndarray] = []
    straight_gap = np.empty(len(seg_len))
    for j in range(len(seg_len)):
        a = v[j] + cut_v[j] * u[j]
        b = v[j + 1] - cut_v[j + 1] * u[j]
        gap = max(seg_len[j] - cut_v[j] - cut_v[j + 1], 0.0)
        straight_gap[j] = gap
        k = max(1, int(np.ceil(gap / step)))
        s = np.linspace(0.0, 1.0, k + 1)[1:] if pieces else np.linspace(0.0, 1.0, k + 1)
        if gap > 1e-12 or not pieces:
            pieces.append(a + s[:, None] * (b - a))
            kappa.append(np.zeros(len(s)))
        if j < n_c and active[j]:
            d = cut[j]
            m = max(8, int(np.ceil(2.0 * d / step)))
            t = np.linspace(0.0, 1.0, m + 1)[1:]
            ctrl = corner_controls(v[j + 1], u_in[j], u_out[j], d, c[j])
            pieces.append(bezier_points(ctrl, t))
            kappa.append(bezier_curvature(ctrl, t))
    path = np.concatenate(pieces)
    curvature = np.concatenate(kappa)
    corners = [
        Corner((float(v[i + 1, 0]), float(v[i + 1, 1])), float(deflection[i]), float(cut[i]),
               str(status[i]), float(f[i] / cut[i]) if cut[i] > 0 else (0.0 if not turning[i] else np.inf))
        for i in range(n_c)
    ]
    turns = _smooth_turns(corners, straight_gap, signs) if n_c else 0
    return path, curvature, corners, turns


# ---------------------------------------------------------------------------------------------
# the whole pipeline
# ---------------------------------------------------------------------------------------------
def _polyline_length(points: np.ndarray) -> float:
    if len(points) < 2:
        return 0.0
    d = np.diff(points, axis=0)
    return float(np.hypot(d[:, 0], d[:, 1]).sum())


def smooth_path(
    grid: GridMap,
    path: Any,
    clearance: float = 0.0,
    max_curvature: float | None = None,
    *,
    inflate: bool = False,
    handle: str = "arc",
    step: float | None = None,
    max_cut: float | None = None,
) -> SmoothingResult:
    """Post-process a planner's cell path (paper §3.1.2): key nodes, redundant-node removal and
    cubic Bézier corner smoothing (Eq. 14). See the module docstring for the rules.

    Args:
        grid: the map the path was planned on.
        path: ``(N, 2)`` integer cells ``(x, y)`` or a successful :class:`PlanResult` (its time and
            method then fill the ``planner`` row of the table).
        clearance: metres every shortcut and corner curve keeps from obstacles (e.g.
            ``VehicleParams().radius``); the planner's own steps are kept as they are.
        max_curvature: the bicycle model's ``κ_max = tan(δ_max)/L`` in 1/m
            (``VehicleParams().max_curvature``); ``None`` means unconstrained.
        inflate: line-of-sight tests against ``grid.inflated(clearance)`` as well.
        handle: ``"arc"`` (near-circular corners, default) or ``"g2"`` (curvature-continuous).
        step: spacing (m) of the dense output path; default a tenth of a cell.
        max_cut: upper bound (m) on how far before a corner its curve may start.

    Raises:
        ValueError: a path that is not a valid cell path on ``grid`` or a bad option.
    """
    from planners.result import PlanResult

    method, planner_time = "planner", 0.0
    if isinstance(path, PlanResult):
        if not path.success:
            raise ValueError(f"smooth_path: cannot post-process a failed plan ({path.reason})")
        method, planner_time = path.method or "planner", float(path.time_s)
        path = path.path
    cells = np.asarray(path)
    if cells.ndim == 2 and cells.shape[1] == 2 and np.issubdtype(cells.dtype, np.floating):
        if not np.array_equal(cells, np.round(cells)):
            raise ValueError("smooth_path: path must hold integer cells (x, y), got fractional values")
        cells = cells.astype(np.int64)
    ok, reason = validate_path(grid.blocked, cells)
    if not ok:
        raise ValueError(f"smooth_path: invalid path on map {grid.name!r}: {reason}")
    cells = cells.astype(np.int64)
    if not (np.isfinite(clearance) and clearance >= 0):
        raise ValueError(f"smooth_path: clearance must be a finite number >= 0 (metres), got {clearance}")
    if max_curvature is not None and not (np.isfinite(max_curvature) and max_curvature > 0):
        raise ValueError(f"smooth_path: max_curvature must be > 0 (1/m) or None, got {max_curvature}")
    if handle not in HANDLES:
        raise ValueError(f"smooth_path: handle must be one of {HANDLES}, got {handle!r}")
    if step is not None and not (np.isfinite(step) and step > 0):
        raise ValueError(f"smooth_path: step must be > 0 (metres), got {step}")
    if max_cut is not None and not (np.isfinite(max_cut) and max_cut > 0):
        raise ValueError(f"smooth_path: max_cut must be > 0 (metres) or None, got {max_cut}")
    res = float(grid.resolution)
    clearance = float(clearance)

    stages: dict[str, Stage] = {}

    def add(name: str, pts_cells: np.ndarray | None, pts: np.ndarray, turns: int, dt: float) -> None:
        stages[name] = Stage(name, pts, _polyline_length(pts), turns, dt, pts_cells)

    world = grid.cell_to_world(cells)
    add("planner", cells, world, count_turns(cells), planner_time)

    t0 = time.perf_counter()
    key = key_nodes(cells)
    add("key_nodes", key, grid.cell_to_world(key), count_turns(key), time.perf_counter() - t0)

    t0 = time.perf_counter()
    short = remove_redundant_nodes(grid, key, clearance, inflate)
    add("redundant_removed", short, grid.cell_to_world(short), count_turns(short), time.perf_counter() - t0)

    t0 = time.perf_counter()
    dense, kappa, corners, turns = smooth_corners(
        grid, grid.cell_to_world(short), clearance, max_curvature, handle, step, max_cut)
    add("bezier", None, dense, turns, time.perf_counter() - t0)

    reach = max(2.0 * clearance, 2.0 * res)
    min_clear = float(points_obstacle_distance(grid.blocked, grid.clearance, dense, res, reach).min())
    return SmoothingResult(
        stages, dense, kappa, corners, clearance, max_curvature, min_clear, method,
        {"inflate": inflate, "handle": handle, "step": step if step is not None else res / 10.0,
         "max_cut": max_cut},
    )
