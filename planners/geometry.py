"""The geometry core shared by the planners and the env: grid lines and the one path-validity rule,
angles, polylines (arc length, projection, point at arc length) and grid look-ups.

The env (:mod:`bjadwa_env`), the DWA, the post-processing and the fusion all import these; each
compiled kernel here is ``numba.njit(cache=True)`` and callable from other kernels.

Validity rule (one for all planners): a step between two cell centres is legal only if every
cell touched by the segment joining them is free — touching at a corner counts. So an 8-connected
diagonal step needs both orthogonal neighbours free (no corner cutting), and 24-neighbourhood or
any-angle steps never clip an obstacle.

The supercover is computed exactly in integer arithmetic (doubled coordinates), so there are no
floating-point misses at lattice corners.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def _floordiv(a: int, b: int) -> int:
    # b > 0; numba's integer // floors like Python's.
    return a // b


@njit(cache=True)
def _column_rows(c: int, x0: int, y0: int, x1: int, y1: int) -> tuple[int, int]:
    """Rows ``[r_lo, r_hi]`` of column ``c`` touched by the centre-to-centre segment
    ``(x0, y0)→(x1, y1)`` with ``x0 < x1``, in doubled coordinates (centres at odd numbers, cell ``c``
    spans ``[2c, 2c + 2]``): ``y`` (doubled) ``= N / DX`` with ``N = Y0·DX + (X − X0)·DY``."""
    X0 = 2 * x0 + 1
    Y0 = 2 * y0 + 1
    DX = 2 * (x1 - x0)  # > 0
    DY = 2 * (y1 - y0)
    xa = max(2 * c, X0)
    xb = min(2 * c + 2, X0 + DX)
    na = Y0 * DX + (xa - X0) * DY
    nb = Y0 * DX + (xb - X0) * DY
    if na > nb:
        na, nb = nb, na
    # rows r with 2r <= yb and 2r + 2 >= ya  ->  r in [ceil(ya/2) - 1, floor(yb/2)]
    return -_floordiv(-na, 2 * DX) - 1, _floordiv(nb, 2 * DX)


@njit(cache=True)
def segment_is_free(blocked: np.ndarray, x0: int, y0: int, x1: int, y1: int) -> bool:
    """True if every cell the centre-to-centre segment (x0,y0)→(x1,y1) touches is free.

    Cells outside the map count as blocked.
    """
    h, w = blocked.shape
    if x0 > x1:
        x0, y0, x1, y1 = x1, y1, x0, y0
    if x0 < 0 or x1 >= w or min(y0, y1) < 0 or max(y0, y1) >= h:
        return False
    if x0 == x1:
        lo, hi = (y0, y1) if y0 <= y1 else (y1, y0)
        for y in range(lo, hi + 1):
            if blocked[y, x0]:
                return False
        return True
    for c in range(x0, x1 + 1):
        # both ends are centres inside the map, so 0 <= r_lo and r_hi < h
        r_lo, r_hi = _column_rows(c, x0, y0, x1, y1)
        for r in range(r_lo, r_hi + 1):
            if blocked[r, c]:
                return False
    return True


@njit(cache=True)
def _supercover(x0: int, y0: int, x1: int, y1: int) -> np.ndarray:
    if x0 > x1:
        x0, y0, x1, y1 = x1, y1, x0, y0
    out = np.empty((2 * (abs(x1 - x0) + abs(y1 - y0)) + 4, 2), dtype=np.int64)
    n = 0
    if x0 == x1:
        lo, hi = (y0, y1) if y0 <= y1 else (y1, y0)
        for y in range(lo, hi + 1):
            out[n, 0] = x0
            out[n, 1] = y
            n += 1
        return out[:n]
    for c in range(x0, x1 + 1):
        r_lo, r_hi = _column_rows(c, x0, y0, x1, y1)
        for r in range(r_lo, r_hi + 1):
            out[n, 0] = c
            out[n, 1] = r
            n += 1
    return out[:n]


def supercover(a: tuple[int, int], b: tuple[int, int]) -> np.ndarray:
    """All cells ``(x, y)`` touched by the segment between the centres of cells ``a`` and ``b``
    (corner touches included), ordered by column. Cells may lie outside a map's bounds."""
    return _supercover(int(a[0]), int(a[1]), int(b[0]), int(b[1]))


@njit(cache=True)
def point_segment_distance(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> float:
    """Euclidean distance from point ``p`` to the closed segment ``a``–``b``."""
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
def path_length(path: np.ndarray) -> float:
    """Euclidean length of a polyline ``(N, 2)`` in cells."""
    total = 0.0
    for i in range(1, path.shape[0]):
        dx = path[i, 0] - path[i - 1, 0]
        dy = path[i, 1] - path[i - 1, 1]
        total += np.sqrt(dx * dx + dy * dy)
    return total


def count_turns(path: np.ndarray, tol: float = 1e-9) -> int:
    """Number of direction changes along a polyline (collinear points and repeats are ignored)."""
    p = np.asarray(path, dtype=np.float64)
    if len(p) < 3:
        return 0
    d = np.diff(p, axis=0)
    n = np.hypot(d[:, 0], d[:, 1])
    d = d[n > tol] / n[n > tol, None]
    if len(d) < 2:
        return 0
    cross = d[:-1, 0] * d[1:, 1] - d[:-1, 1] * d[1:, 0]
    dot = np.sum(d[:-1] * d[1:], axis=1)
    return int(np.count_nonzero((np.abs(cross) > 1e-7) | (dot < 0)))


def validate_path(
    blocked: np.ndarray, path: np.ndarray, start: tuple[int, int] | None = None,
    goal: tuple[int, int] | None = None,
) -> tuple[bool, str]:
    """Check a cell path against the validity rule. Returns ``(ok, reason)``."""
    blocked = np.asarray(blocked, dtype=np.bool_)
    p = np.asarray(path)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) == 0:
        return False, f"path must be a non-empty (N, 2) array, got shape {p.shape}"
    if not np.issubdtype(p.dtype, np.integer):
        return False, f"path must hold integer cells, got dtype {p.dtype}"
    if start is not None and tuple(int(v) for v in p[0]) != tuple(start):
        return False, f"path starts at {tuple(p[0])}, not at start {tuple(start)}"
    if goal is not None and tuple(int(v) for v in p[-1]) != tuple(goal):
        return False, f"path ends at {tuple(p[-1])}, not at goal {tuple(goal)}"
    h, w = blocked.shape
    for i, (x, y) in enumerate(p):
        if not (0 <= x < w and 0 <= y < h):
            return False, f"node {i} ({x}, {y}) is outside the {w}x{h} map"
        if blocked[y, x]:
            return False, f"node {i} ({x}, {y}) is blocked"
    for i in range(1, len(p)):
        x0, y0 = int(p[i - 1, 0]), int(p[i - 1, 1])
        x1, y1 = int(p[i, 0]), int(p[i, 1])
        if (x0, y0) == (x1, y1):
            return False, f"step {i} repeats cell ({x0}, {y0})"
        if not segment_is_free(blocked, x0, y0, x1, y1):
            return False, f"step {i} ({x0}, {y0})->({x1}, {y1}) touches a blocked cell"
    return True, "ok"


# ---------------------------------------------------------------------------------------- angles
@njit(cache=True)
def wrap_angle(a):
    """The angle ``a`` (rad; a float or an array) wrapped into ``[-π, π)``."""
    return (a + np.pi) % (2.0 * np.pi) - np.pi


# ---------------------------------------------------------------------------------------- polylines
@njit(cache=True)
def arc_lengths(path: np.ndarray) -> np.ndarray:
    """Cumulative arc length ``(N,)`` of a polyline ``(N, 2)``, 0 at its start."""
    n = path.shape[0]
    cum = np.zeros(n)
    for i in range(1, n):
        cum[i] = cum[i - 1] + np.hypot(path[i, 0] - path[i - 1, 0], path[i, 1] - path[i - 1, 1])
    return cum


@njit(cache=True)
def project_onto_polyline(path: np.ndarray, cum: np.ndarray, x: float, y: float, first: int, stop: int,
                          by_length: bool = False) -> tuple[int, float, float, float, float, float]:
    """The point of the segments ``first <= i < stop`` of the polyline nearest ``(x, y)`` (the first
    of equally near ones; zero-length segments are skipped).

    Returns ``(i, s, lateral, heading, qx, qy)``: the segment, the arc length of the point ``q``, the
    signed lateral offset of ``(x, y)`` from the segment's line (positive to the left, the ``+y``
    side of a path along ``+x``), the segment's heading and ``q``; ``i = -1`` (and zeros) when no
    segment of the range has a length.

    Two floating-point orders of the same projection (equal up to rounding): by default the
    segment parameter ``u`` divides by the squared length ``l²`` and ``s`` interpolates ``cum``
    (the planners'); ``by_length=True`` divides by ``l·l`` with ``l = √l²`` and takes
    ``s = cum[i] + u·l`` (the env's). Each caller keeps the order it has always used, so that
    results stay bit-identical across releases (docs/reproducibility.md)."""
    best = np.inf
    k = -1
    bu = 0.0
    for i in range(max(first, 0), min(stop, path.shape[0] - 1)):
        ax, ay = path[i, 0], path[i, 1]
        sx, sy = path[i + 1, 0] - ax, path[i + 1, 1] - ay
        l2 = sx * sx + sy * sy
        if l2 <= 0.0:
            continue
        if by_length:
            length = np.sqrt(l2)
            l2 = length * length
        u = ((x - ax) * sx + (y - ay) * sy) / l2
        u = min(max(u, 0.0), 1.0)
        qx = ax + u * sx - x
        qy = ay + u * sy - y
        d2 = qx * qx + qy * qy
        if d2 < best:
            best = d2
            k = i
            bu = u
    if k < 0:
        return -1, 0.0, 0.0, 0.0, 0.0, 0.0
    ax, ay = path[k, 0], path[k, 1]
    sx, sy = path[k + 1, 0] - ax, path[k + 1, 1] - ay
    length = np.sqrt(sx * sx + sy * sy)
    s = cum[k] + bu * length if by_length else cum[k] + bu * (cum[k + 1] - cum[k])
    lateral = (sx * (y - ay) - sy * (x - ax)) / length
    return k, s, lateral, np.arctan2(sy, sx), ax + bu * sx, ay + bu * sy


@njit(cache=True)
def point_at(path: np.ndarray, cum: np.ndarray, s: float) -> tuple[float, float]:
    """The polyline's point at arc length ``s`` (clamped to its ends)."""
    n = path.shape[0]
    if s <= 0.0 or n == 1:
        return path[0, 0], path[0, 1]
    if s >= cum[n - 1]:
        return path[n - 1, 0], path[n - 1, 1]
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if cum[mid] <= s:
            lo = mid
        else:
            hi = mid
    seg = cum[hi] - cum[lo]
    t = 0.0 if seg == 0.0 else (s - cum[lo]) / seg
    return (path[lo, 0] + t * (path[hi, 0] - path[lo, 0]),
            path[lo, 1] + t * (path[hi, 1] - path[lo, 1]))


@njit(cache=True)
def points_at(path: np.ndarray, cum: np.ndarray, s: np.ndarray) -> np.ndarray:
    """:func:`point_at` of each arc length in ``s`` → ``(len(s), 2)``."""
    out = np.empty((s.shape[0], 2))
    for i in range(s.shape[0]):
        out[i, 0], out[i, 1] = point_at(path, cum, s[i])
    return out


# ------------------------------------------------------------------------------------ grid look-ups
@njit(cache=True, inline="always")
def bilinear(values: np.ndarray, res: float, x: float, y: float) -> float:
    """Bilinear interpolation at the world point ``(x, y)`` of ``values (H, W)`` sampled at the
    centres of cells of size ``res`` (clamped to the outermost centres).

    Inlined into its compiled callers (the DWA's static look-up runs it per car disc and rollout
    step, where a call into another module's kernel costs more than the interpolation)."""
    h, w = values.shape
    fx = min(max(x / res - 0.5, 0.0), w - 1.0)
    fy = min(max(y / res - 0.5, 0.0), h - 1.0)
    ix = min(int(fx), max(w - 2, 0))
    iy = min(int(fy), max(h - 2, 0))
    jx = min(ix + 1, w - 1)
    jy = min(iy + 1, h - 1)
    ux = fx - ix
    uy = fy - iy
    return ((1 - uy) * ((1 - ux) * values[iy, ix] + ux * values[iy, jx])
            + uy * ((1 - ux) * values[jy, ix] + ux * values[jy, jx]))


# ------------------------------------------------------------------------ distances to blocked cells
# cells are closed squares of side `res`; the outside of the map counts as blocked
@njit(cache=True)
def point_box_distance(px: float, py: float, x0: float, y0: float, x1: float, y1: float) -> float:
    """Distance from the point ``p`` to the closed axis-aligned box ``[x0, x1] × [y0, y1]``."""
    dx = max(x0 - px, 0.0, px - x1)
    dy = max(y0 - py, 0.0, py - y1)
    return np.sqrt(dx * dx + dy * dy)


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
    best = min(point_box_distance(ax, ay, x0, y0, x1, y1), point_box_distance(bx, by, x0, y0, x1, y1))
    best = min(best, point_segment_distance(x0, y0, ax, ay, bx, by))
    best = min(best, point_segment_distance(x1, y0, ax, ay, bx, by))
    best = min(best, point_segment_distance(x0, y1, ax, ay, bx, by))
    best = min(best, point_segment_distance(x1, y1, ax, ay, bx, by))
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
def point_obstacle_distance(blocked: np.ndarray, clearance: np.ndarray, px: float, py: float,
                            res: float, reach: float) -> float:
    """Exact distance (m) from the world point ``(px, py)`` to the nearest blocked cell or the map
    border (0 inside a blocked cell or off the map), capped at ``reach``.

    ``clearance`` is the grid's distance transform (:attr:`planners.grid.GridMap.clearance`): a
    point whose cell centre is far from every blocked centre is settled from it without the scan;
    pass an empty ``(0, 0)`` array to always scan."""
    h, w = blocked.shape
    best = min(reach, _border_distance(px, py, w * res, h * res))
    c = int(np.floor(px / res))
    r = int(np.floor(py / res))
    if c < 0 or r < 0 or c >= w or r >= h or blocked[r, c]:
        return 0.0
    if clearance.shape[0] > 0:
        off = np.hypot(px - (c + 0.5) * res, py - (r + 0.5) * res)
        # lower bound: |p - B| >= |centre_c - centre_B| - |p - centre_c| - half diagonal of B
        if clearance[r, c] - off - res * np.sqrt(0.5) >= best:
            return best
    c_lo = max(0, int(np.floor((px - best) / res)))
    c_hi = min(w - 1, int(np.floor((px + best) / res)))
    r_lo = max(0, int(np.floor((py - best) / res)))
    r_hi = min(h - 1, int(np.floor((py + best) / res)))
    for rr in range(r_lo, r_hi + 1):
        for cc in range(c_lo, c_hi + 1):
            if blocked[rr, cc]:
                d = point_box_distance(px, py, cc * res, rr * res, (cc + 1) * res, (rr + 1) * res)
                if d < best:
                    best = d
    return best


@njit(cache=True)
def points_obstacle_distance(blocked: np.ndarray, clearance: np.ndarray, points: np.ndarray,
                             res: float, reach: float) -> np.ndarray:
    """Exact distance (m) from each world point ``(N, 2)`` to the nearest blocked cell or the map
    border, capped at ``reach``.

    ``clearance`` as for :func:`point_obstacle_distance`.
    """
    out = np.empty(points.shape[0])
    for i in range(points.shape[0]):
        out[i] = point_obstacle_distance(blocked, clearance, points[i, 0], points[i, 1], res, reach)
    return out


# ---------------------------------------------------------------------------------------- shapes
@njit(cache=True)
def point_in_poly(poly: np.ndarray, px: float, py: float) -> bool:
    """True if ``(px, py)`` lies in the convex polygon ``poly (N, 2)`` (either orientation; the
    boundary counts as inside)."""
    sign = 0.0
    n = poly.shape[0]
    for i in range(n):
        ax, ay = poly[i, 0], poly[i, 1]
        bx, by = poly[(i + 1) % n, 0], poly[(i + 1) % n, 1]
        cr = (bx - ax) * (py - ay) - (by - ay) * (px - ax)
        if cr != 0.0:
            if sign == 0.0:
                sign = cr
            elif sign * cr < 0.0:
                return False
    return True


@njit(cache=True)
def poly_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Distance between two convex polygons (0 if they overlap)."""
    na = a.shape[0]
    nb = b.shape[0]
    if point_in_poly(a, b[0, 0], b[0, 1]) or point_in_poly(b, a[0, 0], a[0, 1]):
        return 0.0
    best = np.inf
    for i in range(na):
        for j in range(nb):
            jn = (j + 1) % nb
            d = point_segment_distance(a[i, 0], a[i, 1], b[j, 0], b[j, 1], b[jn, 0], b[jn, 1])
            if d < best:
                best = d
            i_n = (i + 1) % na
            d = point_segment_distance(b[j, 0], b[j, 1], a[i, 0], a[i, 1], a[i_n, 0], a[i_n, 1])
            if d < best:
                best = d
    # edges crossing without a vertex inside
    for i in range(na):
        ax, ay = a[i, 0], a[i, 1]
        bx, by = a[(i + 1) % na, 0], a[(i + 1) % na, 1]
        for j in range(nb):
            cx, cy = b[j, 0], b[j, 1]
            ex, ey = b[(j + 1) % nb, 0], b[(j + 1) % nb, 1]
            d1 = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
            d2 = (bx - ax) * (ey - ay) - (by - ay) * (ex - ax)
            d3 = (ex - cx) * (ay - cy) - (ey - cy) * (ax - cx)
            d4 = (ex - cx) * (by - cy) - (ey - cy) * (bx - cx)
            if d1 * d2 < 0.0 and d3 * d4 < 0.0:
                return 0.0
    return best


@njit(cache=True)
def box_corners(x: float, y: float, ang: float, hl: float, hw: float, out: np.ndarray) -> None:
    """The four corners (counter-clockwise in a y-up frame) of an oriented rectangle into ``out``."""
    c = np.cos(ang)
    s = np.sin(ang)
    lx = (hl, -hl, -hl, hl)
    ly = (hw, hw, -hw, -hw)
    for i in range(4):
        out[i, 0] = x + lx[i] * c - ly[i] * s
        out[i, 1] = y + lx[i] * s + ly[i] * c


@njit(cache=True)
def poly_point_distance(poly: np.ndarray, px: float, py: float) -> float:
    """Distance from ``(px, py)`` to the convex polygon ``poly (N, 2)`` (0 inside)."""
    if point_in_poly(poly, px, py):
        return 0.0
    best = np.inf
    n = poly.shape[0]
    for i in range(n):
        d = point_segment_distance(px, py, poly[i, 0], poly[i, 1], poly[(i + 1) % n, 0], poly[(i + 1) % n, 1])
        if d < best:
            best = d
    return best


@njit(cache=True)
def box_obstacle_distance(blocked: np.ndarray, res: float, x: float, y: float, ang: float, hl: float,
                          hw: float, cap: float) -> float:
    """Exact distance (m) from the oriented rectangle (centre ``(x, y)``, heading ``ang``, half length
    ``hl`` and half width ``hw``) to the blocked cells and the outside of the map (0 when it touches
    or overlaps one), capped at ``cap``."""
    h, w = blocked.shape
    ego = np.empty((4, 2))
    box_corners(x, y, ang, hl, hw, ego)
    reach = np.sqrt(hl * hl + hw * hw) + cap
    cell = np.empty((4, 2))
    d_static = cap
    if not (0.0 <= x <= w * res and 0.0 <= y <= h * res):
        d_static = 0.0                  # the reference point is off the map: inside "blocked"
    # outside the map only the ring of cells around it matters (it is nearer than any cell beyond)
    x0 = max(int(np.floor((x - reach) / res)), -1)
    x1 = min(int(np.floor((x + reach) / res)), w)
    y0 = max(int(np.floor((y - reach) / res)), -1)
    y1 = min(int(np.floor((y + reach) / res)), h)
    for cy in range(y0, y1 + 1):
        for cx in range(x0, x1 + 1):
            if 0 <= cx < w and 0 <= cy < h and not blocked[cy, cx]:
                continue
            # a blocked cell or one outside the map: its square
            ccx = (cx + 0.5) * res
            ccy = (cy + 0.5) * res
            # quick reject by centre distance
            ddx = abs(ccx - x) - 0.5 * res
            ddy = abs(ccy - y) - 0.5 * res
            lower = np.sqrt(max(ddx, 0.0) ** 2 + max(ddy, 0.0) ** 2) - np.sqrt(hl * hl + hw * hw)
            if lower >= d_static:
                continue
            box_corners(ccx, ccy, 0.0, 0.5 * res, 0.5 * res, cell)
            d = poly_distance(ego, cell)
            if d < d_static:
                d_static = d
    return d_static
