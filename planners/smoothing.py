"""Path post-processing (paper §2.3 and §3.1.2, Fig. 10, Table 2).

Three stages (the paper's) turn a planner's cell path into a reference path a car can drive, and
a fourth (ours) keeps it clear of the obstacles:

1. **Key nodes** — the turning points of the cell path (collinear runs collapse to their ends).
2. **Redundant nodes removed** — greedy line of sight over the key nodes: from each kept node,
   jump to the farthest later key node it can see (by default the same is also run over every
   cell of the path and the shorter result kept: greedy shortcutting is a heuristic, and either
   candidate set wins on some paths). A shortcut is legal under the one validity rule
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

4. **Elastic band** (ours; not one of the paper's stages) — the fusion's reference path is
   the dense polyline through the smoothed path (:func:`resample_polyline`), relaxed away from
   obstacles closer than a clearance (:func:`relax_path`, after Quinlan & Khatib 1993): points
   are pushed up the distance transform's gradient while a smoothing term keeps the band taut,
   and a point moves only where it stays at least as clear as before, so the relaxed path is
   never closer to the obstacles than its input. ``FusionConfig.relax_clearance`` switches it
   (0 = off; the "A* + DWA" baseline has it off).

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

from planners.geometry import (
    bilinear,
    count_turns,
    path_length,
    point_obstacle_distance,
    points_obstacle_distance,
    segment_is_free,
    segment_obstacle_distance,
    validate_path,
)
from planners.grid import GridMap

STAGE_NAMES = ("planner", "key_nodes", "redundant_removed", "bezier")
STAGE_LABELS = {
    "planner": "planner path",
    "key_nodes": "key nodes extracted",
    "redundant_removed": "redundant nodes removed",
    "bezier": "path smoothing (cubic Bezier)",
}
HANDLES = ("arc", "g2")
LINE_OF_SIGHT = ("best", "key_nodes", "cells")


# ---------------------------------------------------------------------------------------------
# stages 1 and 2: key nodes, redundant-node removal
# ---------------------------------------------------------------------------------------------
def key_nodes(path: np.ndarray) -> np.ndarray:
    """The turning points of a cell path ``(N, 2)``: start, goal and every node where the step
    direction changes (exact integer test)."""
    p = np.asarray(path, dtype=np.int64)
    return p[key_node_indices(p)]


def key_node_indices(path: np.ndarray) -> np.ndarray:
    """Indices of :func:`key_nodes` in ``path``."""
    p = np.asarray(path, dtype=np.int64)
    if len(p) < 3:
        return np.arange(len(p))
    d = np.diff(p, axis=0)
    cross = d[:-1, 0] * d[1:, 1] - d[:-1, 1] * d[1:, 0]
    dot = d[:-1, 0] * d[1:, 0] + d[:-1, 1] * d[1:, 1]
    turn = (cross != 0) | (dot <= 0)
    return np.flatnonzero(np.concatenate([[True], turn, [True]]))


@njit(cache=True)
def greedy_line_of_sight(mask: np.ndarray, blocked: np.ndarray, nodes: np.ndarray, res: float,
                          clearance: float, horizon: int) -> np.ndarray:
    """Indices of the nodes kept by greedy line-of-sight removal: from each kept node, the farthest
    of the next ``horizon`` nodes (all when ``horizon <= 0``) whose segment is free on ``mask`` and,
    when ``clearance > 0``, at least ``clearance`` metres from the blocked cells of ``blocked``."""
    n = nodes.shape[0]
    keep = np.empty(n, np.int64)
    keep[0] = 0
    k = 1
    i = 0
    while i < n - 1:
        nxt = i + 1  # the planner's own step is always legal
        last = n - 1 if horizon <= 0 else min(n - 1, i + horizon)
        for j in range(last, i + 1, -1):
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


@njit(cache=True)
def _all_steps_free(blocked: np.ndarray, path: np.ndarray) -> bool:
    h, w = blocked.shape
    for i in range(path.shape[0]):
        x, y = path[i, 0], path[i, 1]
        if x < 0 or y < 0 or x >= w or y >= h or blocked[y, x]:
            return False
        if i > 0:
            if x == path[i - 1, 0] and y == path[i - 1, 1]:
                return False
            if not segment_is_free(blocked, path[i - 1, 0], path[i - 1, 1], x, y):
                return False
    return True


def _check_cells(grid: GridMap, cells: np.ndarray) -> tuple[bool, str]:
    """:func:`planners.geometry.validate_path`, with a compiled fast path for valid input."""
    if (cells.ndim == 2 and cells.shape[1] == 2 and len(cells) and np.issubdtype(cells.dtype, np.integer)
            and _all_steps_free(grid.blocked, np.ascontiguousarray(cells, dtype=np.int64))):
        return True, "ok"
    return validate_path(grid.blocked, cells)


def remove_redundant_nodes(grid: GridMap, nodes: np.ndarray, clearance: float = 0.0,
                           inflate: bool = False, horizon: int | None = None) -> np.ndarray:
    """Greedy line-of-sight shortcutting of a node sequence (cells ``(N, 2)``); see module doc.

    ``horizon`` bounds how many nodes ahead a shortcut may reach (``None``: to the goal).
    """
    return nodes[redundant_node_indices(grid, nodes, clearance, inflate, horizon)]


def redundant_node_indices(grid: GridMap, nodes: np.ndarray, clearance: float = 0.0,
                           inflate: bool = False, horizon: int | None = None) -> np.ndarray:
    """Indices into ``nodes`` of the nodes :func:`remove_redundant_nodes` keeps."""
    nodes = np.ascontiguousarray(nodes, dtype=np.int64)
    if len(nodes) < 3:
        return np.arange(len(nodes))
    mask = grid.inflated(clearance) if inflate else grid.blocked
    return greedy_line_of_sight(mask, grid.blocked, nodes, float(grid.resolution), float(clearance),
                                 0 if horizon is None else max(1, int(horizon)))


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
    return _bernstein3(t) @ ctrl


def bezier_curvature(ctrl: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Signed curvature ``κ = (x'y'' - y'x'') / |B'|³`` of cubic Béziers at ``t`` → ``(..., T)``."""
    d1 = _bernstein3_d1(t) @ ctrl
    d2 = _bernstein3_d2(t) @ ctrl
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


@njit(cache=True)
def _unit_peak_curvature(u_in: np.ndarray, u_out: np.ndarray, c: np.ndarray, samples: int) -> np.ndarray:
    n = u_in.shape[0]
    out = np.zeros(n)
    for i in range(n):
        # d = 1 around V = 0: P0 = -u_in, P1 = -(1-c) u_in, P2 = (1-c) u_out, P3 = u_out;
        # B' = 3[(1-t)² a + 2(1-t)t b + t² e], B'' = 6[(1-t)(b - a) + t(e - b)] with the control
        # polygon's legs a = P1 - P0, b = P2 - P1, e = P3 - P2
        ax, ay = c[i] * u_in[i, 0], c[i] * u_in[i, 1]
        bx = (1.0 - c[i]) * (u_in[i, 0] + u_out[i, 0])
        by = (1.0 - c[i]) * (u_in[i, 1] + u_out[i, 1])
        ex, ey = c[i] * u_out[i, 0], c[i] * u_out[i, 1]
        best = 0.0
        for j in range(samples):
            t = j / (samples - 1)
            s = 1.0 - t
            d1x = 3.0 * (s * s * ax + 2.0 * s * t * bx + t * t * ex)
            d1y = 3.0 * (s * s * ay + 2.0 * s * t * by + t * t * ey)
            d2x = 6.0 * (s * (bx - ax) + t * (ex - bx))
            d2y = 6.0 * (s * (by - ay) + t * (ey - by))
            sp = np.sqrt(d1x * d1x + d1y * d1y)
            if sp > 0.0:
                best = max(best, abs(d1x * d2y - d1y * d2x) / (sp * sp * sp))
        out[i] = best
    return out


def unit_peak_curvature(u_in: np.ndarray, u_out: np.ndarray, c: np.ndarray) -> np.ndarray:
    """``max_t |κ(t)|`` of the corner curve with cut ``d = 1`` (curvature scales as ``1/d``),
    sampled at 257 parameters."""
    return _unit_peak_curvature(np.ascontiguousarray(u_in, dtype=np.float64),
                                np.ascontiguousarray(u_out, dtype=np.float64),
                                np.ascontiguousarray(c, dtype=np.float64), 257)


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


@njit(cache=True)
def _ragged_parameters(counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For pieces with ``counts[i]`` samples each: the piece of every sample and its parameter
    ``k / counts[i]`` for ``k = 1..counts[i]`` (the piece's start is the previous piece's end)."""
    counts = np.asarray(counts, dtype=np.int64)
    piece = np.repeat(np.arange(len(counts)), counts)
    starts = np.cumsum(counts) - counts
    local = np.arange(int(counts.sum())) - np.repeat(starts, counts) + 1
    return piece, local / np.repeat(counts, counts).astype(np.float64)


@njit(cache=True)
def _collision_free_cuts(blocked: np.ndarray, clear: np.ndarray, res: float, vert: np.ndarray,
                         u_in: np.ndarray, u_out: np.ndarray, c: np.ndarray, cap: np.ndarray,
                         lo: np.ndarray, active: np.ndarray, clearance: float, n_ladder: int,
                         spacing: float) -> np.ndarray:
    """Per corner, the largest cut ``d`` on the ladder ``cap·(lo/cap)^(k/(n-1))`` whose curve keeps
    ``clearance`` (or as much as the two legs it replaces keep); 0 where none does.

    The curve is sampled at most ``2d/(m-1) <= spacing`` apart, so every point of it is within
    ``d/(m-1)`` of a sample: requiring that much distance at the samples proves the whole curve
    collision-free.
    """
    n = vert.shape[0]
    cut = np.zeros(n)
    for i in range(n):
        if not active[i]:
            continue
        vx, vy = vert[i, 0], vert[i, 1]
        ix, iy, ox, oy = u_in[i, 0], u_in[i, 1], u_out[i, 0], u_out[i, 1]
        steps = n_ladder if cap[i] > lo[i] else 1
        for k in range(steps):
            d = cap[i] if steps == 1 else cap[i] * (lo[i] / cap[i]) ** (k / (steps - 1))
            m = min(4096, max(16, int(np.ceil(2.0 * d / spacing)) + 1))
            margin = d / (m - 1)
            reach = clearance + margin + 1e-9
            p0x, p0y = vx - d * ix, vy - d * iy
            p3x, p3y = vx + d * ox, vy + d * oy
            need = margin
            if clearance > 0.0:
                legs = min(segment_obstacle_distance(blocked, p0x, p0y, vx, vy, res, reach),
                           segment_obstacle_distance(blocked, vx, vy, p3x, p3y, res, reach))
                need = max(min(clearance, legs), margin)
            p1x, p1y = vx - (1.0 - c[i]) * d * ix, vy - (1.0 - c[i]) * d * iy
            p2x, p2y = vx + (1.0 - c[i]) * d * ox, vy + (1.0 - c[i]) * d * oy
            ok = True
            for j in range(m):
                t = j / (m - 1)
                s = 1.0 - t
                b0, b1, b2, b3 = s * s * s, 3.0 * s * s * t, 3.0 * s * t * t, t * t * t  # Eq. 14, B3
                px = b0 * p0x + b1 * p1x + b2 * p2x + b3 * p3x
                py = b0 * p0y + b1 * p1y + b2 * p2y + b3 * p3y
                if point_obstacle_distance(blocked, clear, px, py, res, reach) < need:
                    ok = False
                    break
            if ok:
                cut[i] = d
                break
    return cut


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

    # allocate cuts; drop curvature-infeasible corners (worst first) until the rest fit. Corners
    # compete only with their neighbours, so every infeasible corner that is worse than its left
    # and at least as bad as its right neighbour is dropped in the same round (ties go left).
    active = turning.copy()
    status = np.array(["smooth" if t else "straight" for t in turning], dtype=object)
    while True:
        cap = _allocate_cuts(seg_len, need, active, cap_limit)
        bad = active & (cap < need)
        if not bad.any():
            break
        ratio = np.where(bad, need / np.maximum(cap, 1e-300), -np.inf)
        padded = np.concatenate([[-np.inf], ratio, [-np.inf]])
        drop = bad & (ratio > padded[:-2]) & (ratio >= padded[2:])
        active[drop] = False
        status[drop] = "sharp: curvature"

    # per corner: the largest collision-free cut on a geometric ladder from cap down
    lo = np.maximum(need, cap * 0.02)
    cut = _collision_free_cuts(grid.blocked, grid.clearance, res, v[1:-1], u_in, u_out, c, cap, lo,
                               active, float(clearance), 10, res / 32.0)
    collided = active & (cut <= 0.0)
    status[collided] = "sharp: collision"
    active &= ~collided

    # assemble the dense path: start, straight piece 0, corner 0, straight piece 1, corner 1, ...
    cut_v = np.concatenate([[0.0], cut, [0.0]])
    a = v[:-1] + cut_v[:-1, None] * u
    b = v[1:] - cut_v[1:, None] * u
    straight_gap = np.maximum(seg_len - cut_v[:-1] - cut_v[1:], 0.0)
    k_straight = np.where(straight_gap > 1e-12, np.maximum(1, np.ceil(straight_gap / step)), 0)
    k_straight = k_straight.astype(np.int64)
    seg_of, s_par = _ragged_parameters(k_straight)
    straight_pts = a[seg_of] + s_par[:, None] * (b - a)[seg_of]
    curved = np.flatnonzero(active)
    m_curve = np.maximum(8, np.ceil(2.0 * cut[curved] / step)).astype(np.int64)
    cor_of, t_par = _ragged_parameters(m_curve)
    ctrl = corner_controls(v[curved + 1], u_in[curved], u_out[curved], cut[curved], c[curved])[cor_of]
    curve_pts = np.einsum("mk,mkd->md", _bernstein3(t_par), ctrl)
    d1 = np.einsum("mk,mkd->md", _bernstein3_d1(t_par), ctrl)
    d2 = np.einsum("mk,mkd->md", _bernstein3_d2(t_par), ctrl)
    speed = np.maximum(np.hypot(d1[:, 0], d1[:, 1]), 1e-300)
    curve_kappa = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / speed**3
    # straight piece j has order 2j, the curve of corner i (between pieces i and i+1) 2i+1
    order = np.concatenate([[-1], 2 * seg_of, 2 * curved[cor_of] + 1])
    idx = np.argsort(order, kind="stable")
    path = np.concatenate([v[:1], straight_pts, curve_pts])[idx]
    curvature = np.concatenate([[0.0], np.zeros(len(straight_pts)), curve_kappa])[idx]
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
    line_of_sight: str = "best",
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
        line_of_sight: the nodes the greedy shortcutting may keep: ``"key_nodes"`` (the paper's
            order of stages), ``"cells"`` (every cell of the path, so a shortcut may leave a
            straight run part-way) or ``"best"`` (default: both, the shorter result).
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
    ok, reason = _check_cells(grid, cells)
    if not ok:
        raise ValueError(f"smooth_path: invalid path on map {grid.name!r}: {reason}")
    cells = np.ascontiguousarray(cells, dtype=np.int64)
    if not (np.isfinite(clearance) and clearance >= 0):
        raise ValueError(f"smooth_path: clearance must be a finite number >= 0 (metres), got {clearance}")
    if max_curvature is not None and not (np.isfinite(max_curvature) and max_curvature > 0):
        raise ValueError(f"smooth_path: max_curvature must be > 0 (1/m) or None, got {max_curvature}")
    if line_of_sight not in LINE_OF_SIGHT:
        raise ValueError(f"smooth_path: line_of_sight must be one of {LINE_OF_SIGHT}, got {line_of_sight!r}")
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
    key_idx = key_node_indices(cells)
    key = cells[key_idx]
    add("key_nodes", key, grid.cell_to_world(key), count_turns(key), time.perf_counter() - t0)

    t0 = time.perf_counter()
    kept = key_idx[redundant_node_indices(grid, key, clearance, inflate)]  # indices into cells
    short = cells[kept]
    if line_of_sight != "key_nodes":
        # over all cells, shortcuts reaching up to twice as far (in path cells) as the longest
        # key-node shortcut, which bounds the greedy scan (quadratic in the path length otherwise)
        horizon = None if line_of_sight == "cells" else 2 * int(np.diff(kept).max(initial=1)) + 16
        from_cells = remove_redundant_nodes(grid, cells, clearance, inflate, horizon)
        if line_of_sight == "cells" or path_length(from_cells) < path_length(short) - 1e-12:
            short = from_cells
    add("redundant_removed", short, grid.cell_to_world(short), count_turns(short), time.perf_counter() - t0)

    t0 = time.perf_counter()
    dense, kappa, corners, turns = smooth_corners(
        grid, grid.cell_to_world(short), clearance, max_curvature, handle, step, max_cut)
    add("bezier", None, dense, turns, time.perf_counter() - t0)

    reach = max(2.0 * clearance, 2.0 * res)
    min_clear = float(points_obstacle_distance(grid.blocked, grid.clearance, dense, res, reach).min())
    return SmoothingResult(
        stages, dense, kappa, corners, clearance, max_curvature, min_clear, method,
        {"inflate": inflate, "line_of_sight": line_of_sight, "handle": handle,
         "step": step if step is not None else res / 10.0, "max_cut": max_cut},
    )


# ---------------------------------------------------------------------------------------------
# stage 4 (ours, after the paper's three): the elastic band of the dense reference path
# ---------------------------------------------------------------------------------------------
def resample_polyline(points: np.ndarray, spacing: float) -> np.ndarray:
    """Insert points so that consecutive points of the polyline are at most ``spacing`` apart."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(pts) < 2:
        return pts.copy()
    seg = np.diff(pts, axis=0)
    n = np.maximum(1, np.ceil(np.hypot(seg[:, 0], seg[:, 1]) / spacing).astype(np.int64))
    idx = np.repeat(np.arange(len(seg)), n)
    frac = (np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)) / n[idx]
    return np.concatenate([pts[idx] + seg[idx] * frac[:, None], pts[-1:]])


@njit(cache=True)
def _field_at(field: np.ndarray, res: float, x: float, y: float) -> float:
    """Obstacle distance at ``(x, y)``: the interpolated field, but never more than the distance to
    the map's border (negative outside), so no point is ever pushed off the map."""
    h, w = field.shape
    border = min(min(x, w * res - x), min(y, h * res - y))
    return min(bilinear(field, res, x, y), border)


@njit(cache=True)
def _relax(pts: np.ndarray, field: np.ndarray, gx: np.ndarray, gy: np.ndarray, res: float,
           clearance: float, iterations: int, push: float, smooth: float, max_step: float) -> None:
    n = pts.shape[0]
    new = pts.copy()
    for _ in range(iterations):
        for i in range(1, n - 1):
            x, y = pts[i, 0], pts[i, 1]
            d = _field_at(field, res, x, y)
            ax = bilinear(gx, res, x, y)
            ay = bilinear(gy, res, x, y)
            norm = max(np.hypot(ax, ay), 1e-9)
            deficit = min(max(clearance - d, 0.0), clearance)
            sx = push * deficit * ax / norm + smooth * (pts[i - 1, 0] + pts[i + 1, 0] - 2.0 * x)
            sy = push * deficit * ay / norm + smooth * (pts[i - 1, 1] + pts[i + 1, 1] - 2.0 * y)
            step = np.hypot(sx, sy)
            if step > max_step:            # small moves: points never overtake their neighbours
                sx *= max_step / step
                sy *= max_step / step
            cx = x + sx
            cy = y + sy
            if _field_at(field, res, cx, cy) >= min(d, clearance) - 1e-9:
                new[i, 0] = cx
                new[i, 1] = cy
            else:
                new[i, 0] = x
                new[i, 1] = y
        pts[1:n - 1] = new[1:n - 1]


def relax_path(grid: GridMap, path: np.ndarray, clearance: float, iterations: int = 60,
               push: float = 0.3, smooth: float = 0.25, max_step: float = 0.1) -> np.ndarray:
    """Elastic-band relaxation (Quinlan & Khatib 1993) of a dense reference path: points closer than
    ``clearance`` m to an obstacle are pushed up the distance transform's gradient, a smoothing term
    keeps the band taut, the end points stay; no point moves more than ``max_step`` m per iteration.
    A point is moved only where the move keeps it at least as clear as before, so the relaxed path is
    never closer to obstacles (of ``grid``) than the original."""
    pts = np.array(path, dtype=np.float64)
    if len(pts) < 3:
        return pts
    res = float(grid.resolution)
    # boundary distance (m) of every cell centre ≈ centre distance − half a cell; its gradient
    field = np.ascontiguousarray(np.maximum(grid.clearance - 0.5 * res, 0.0))
    gy, gx = np.gradient(field, res)
    _relax(pts, field, np.ascontiguousarray(gx), np.ascontiguousarray(gy), res, float(clearance),
           int(iterations), float(push), float(smooth), float(max_step))
    return pts
