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
    # doubled coordinates: centres at odd numbers, cell c spans [2c, 2c + 2]
    X0 = 2 * x0 + 1
    Y0 = 2 * y0 + 1
    DX = 2 * (x1 - x0)  # > 0
    DY = 2 * (y1 - y0)
    for c in range(x0, x1 + 1):
        xa = max(2 * c, X0)
        xb = min(2 * c + 2, X0 + DX)
        # y (doubled) = N / DX with N = Y0*DX + (X - X0)*DY
        na = Y0 * DX + (xa - X0) * DY
        nb = Y0 * DX + (xb - X0) * DY
        if na > nb:
            na, nb = nb, na
        # rows r with 2r <= yb and 2r + 2 >= ya  ->  r in [ceil(ya/2) - 1, floor(yb/2)]
        # both ends are centres inside the map, so 0 <= r_lo and r_hi < h
        r_lo = -_floordiv(-na, 2 * DX) - 1
        r_hi = _floordiv(nb, 2 * DX)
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
    X0 = 2 * x0 + 1
    Y0 = 2 * y0 + 1
    DX = 2 * (x1 - x0)
    DY = 2 * (y1 - y0)
    for c in range(x0, x1 + 1):
        xa = max(2 * c, X0)
        xb = min(2 * c + 2, X0 + DX)
        na = Y0 * DX + (xa - X0) * DY
        nb = Y0 * DX + (xb - X0) * DY
        if na > nb:
            na, nb = nb, na
        r_lo = -_floordiv(-na, 2 * DX) - 1
        r_hi = _floordiv(nb, 2 * DX)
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
def project_onto_polyline(path: np.ndarray, cum: np.ndarray, x: float, y: float, first: int,
                          stop: int) -> tuple[int, float, float, float, float, float]:
    """The point of the segments ``first <= i < stop`` of the polyline nearest ``(x, y)`` (the first
    of equally near ones; zero-length segments are skipped).

    Returns ``(i, s, lateral, heading, qx, qy)``: the segment, the arc length of the point ``q``, the
    signed lateral offset of ``(x, y)`` from the segment's line (positive to the left, the ``+y``
    side of a path along ``+x``), the segment's heading and ``q``; ``i = -1`` (and zeros) when no
    segment of the range has a length."""
    best = np.inf
    k = -1
    bu = 0.0
    for i in range(max(first, 0), min(stop, path.shape[0] - 1)):
        ax, ay = path[i, 0], path[i, 1]
        sx, sy = path[i + 1, 0] - ax, path[i + 1, 1] - ay
        l2 = sx * sx + sy * sy
        if l2 <= 0.0:
            continue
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
    s = cum[k] + bu * (cum[k + 1] - cum[k])
    lateral = (sx * (y - ay) - sy * (x - ax)) / np.sqrt(sx * sx + sy * sy)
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


# ---------------------------------------------------------------------------------------- grid look-ups
@njit(cache=True)
def bilinear(values: np.ndarray, res: float, x: float, y: float) -> float:
    """Bilinear interpolation at the world point ``(x, y)`` of ``values (H, W)`` sampled at the
    centres of cells of size ``res`` (clamped to the outermost centres)."""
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
