"""Compiled geometry of the world: static rectangles from the grid, exact lidar rays, clearances.

All functions are ``numba.njit(cache=True)``; world units are metres and the grid convention is
``planners.grid`` (cell ``(x, y)`` spans ``[x·r, (x+1)·r) × [y·r, (y+1)·r)``). The area outside the
map counts as blocked everywhere (it is walled off in the pymunk space too).

Mover footprints are either discs (``kind == 0``: ``radius``) or oriented rectangles
(``kind == 1``: half length ``hl`` along the heading, half width ``hw``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from planners.geometry import box_corners, box_obstacle_distance, poly_distance, poly_point_distance

INF = np.inf


@njit(cache=True)
def merge_blocked_cells(blocked: np.ndarray) -> np.ndarray:
    """Cover the blocked cells with few axis-aligned rectangles (greedy, row runs grown downwards).

    Returns ``(R, 4)`` int64 rows ``(x0, y0, x1, y1)`` of half-open cell ranges; the rectangles are
    disjoint and their union is exactly the blocked set.
    """
    h, w = blocked.shape
    used = np.zeros((h, w), dtype=np.bool_)
    out = np.empty((h * w, 4), dtype=np.int64)
    n = 0
    for y in range(h):
        x = 0
        while x < w:
            if not blocked[y, x] or used[y, x]:
                x += 1
                continue
            x1 = x
            while x1 < w and blocked[y, x1] and not used[y, x1]:
                x1 += 1
            y1 = y + 1
            while y1 < h:
                ok = True
                for c in range(x, x1):
                    if not blocked[y1, c] or used[y1, c]:
                        ok = False
                        break
                if not ok:
                    break
                y1 += 1
            for yy in range(y, y1):
                for c in range(x, x1):
                    used[yy, c] = True
            out[n, 0] = x
            out[n, 1] = y
            out[n, 2] = x1
            out[n, 3] = y1
            n += 1
            x = x1
    return out[:n].copy()


@njit(cache=True, inline="always")
def _dda_axis(res: float, o: float, c: int, d: float) -> tuple:
    """One axis of the Amanatides & Woo traversal set-up, for a ray from coordinate ``o`` (in cell
    ``c``) with direction component ``d``: ``(step, t_delta, t_max)`` — the cell step (±1), the ray
    length per cell crossed, and the length to the first cell boundary (``inf`` when ``d == 0``)."""
    step = 1 if d > 0 else -1
    if d != 0.0:
        n = (c + 1) * res if d > 0 else c * res
        return step, res / abs(d), (n - o) / d
    return step, INF, INF


@njit(cache=True)
def ray_grid(blocked: np.ndarray, res: float, ox: float, oy: float, dx: float, dy: float,
             max_range: float) -> float:
    """Distance along the unit ray ``(dx, dy)`` from ``(ox, oy)`` to the first blocked cell (or the
    map edge), capped at ``max_range``. Exact cell traversal (Amanatides & Woo 1987); a ray through
    an exact lattice corner hits a blocked cell touching that corner (the grid's rule: touching at a
    corner counts)."""
    h, w = blocked.shape
    gx = ox / res
    gy = oy / res
    cx = int(np.floor(gx))
    cy = int(np.floor(gy))
    if cx < 0 or cy < 0 or cx >= w or cy >= h or blocked[cy, cx]:
        return 0.0
    step_x, t_dx, t_x = _dda_axis(res, ox, cx, dx)
    step_y, t_dy, t_y = _dda_axis(res, oy, cy, dy)
    while True:
        if t_x < t_y:
            t = t_x
            cx += step_x
            t_x += t_dx
        elif t_y < t_x:
            t = t_y
            cy += step_y
            t_y += t_dy
        else:
            # through a corner: the two side cells touch the ray there
            t = t_x
            if t >= max_range:
                return max_range
            if _blocked_or_out(blocked, cx + step_x, cy) or _blocked_or_out(blocked, cx, cy + step_y):
                return t
            cx += step_x
            cy += step_y
            t_x += t_dx
            t_y += t_dy
        if t >= max_range:
            return max_range
        if _blocked_or_out(blocked, cx, cy):
            return t


@njit(cache=True)
def _blocked_or_out(blocked: np.ndarray, cx: int, cy: int) -> bool:
    h, w = blocked.shape
    return cx < 0 or cy < 0 or cx >= w or cy >= h or blocked[cy, cx]


@njit(cache=True)
def ray_circle(ox: float, oy: float, dx: float, dy: float, cx: float, cy: float, r: float) -> float:
    """Smallest ``t >= 0`` with ``|o + t·d - c| = r`` (``inf`` if missed; 0 if ``o`` is inside)."""
    px = ox - cx
    py = oy - cy
    c = px * px + py * py - r * r
    if c <= 0.0:
        return 0.0
    b = px * dx + py * dy
    if b >= 0.0:
        return INF
    disc = b * b - c
    if disc < 0.0:
        return INF
    return -b - np.sqrt(disc)


@njit(cache=True)
def _slab(r: float, u: float, half: float, t0: float, t1: float) -> tuple[float, float, bool]:
    """The ray parameters ``[t0, t1]`` clipped to the slab ``|r + t·u| <= half`` (one axis of a box,
    in its frame), and whether a ray parallel to the slab misses it."""
    if u != 0.0:
        a = (-half - r) / u
        b = (half - r) / u
        if a > b:
            a, b = b, a
        return max(t0, a), min(t1, b), False
    return t0, t1, abs(r) > half


@njit(cache=True)
def ray_box(ox: float, oy: float, dx: float, dy: float, cx: float, cy: float, ang: float,
            hl: float, hw: float) -> float:
    """Smallest ``t >= 0`` at which the ray enters the oriented rectangle (slab method)."""
    c = np.cos(ang)
    s = np.sin(ang)
    # ray in the box frame
    rx = (ox - cx) * c + (oy - cy) * s
    ry = -(ox - cx) * s + (oy - cy) * c
    ux = dx * c + dy * s
    uy = -dx * s + dy * c
    t0, t1, miss = _slab(rx, ux, hl, -INF, INF)
    if miss:
        return INF
    t0, t1, miss = _slab(ry, uy, hw, t0, t1)
    if miss:
        return INF
    if t1 < t0 or t1 < 0.0:
        return INF
    return max(t0, 0.0)


@njit(cache=True)
def lidar_scan(blocked: np.ndarray, res: float, x: float, y: float, phi: float, max_range: float,
               mpos: np.ndarray, mang: np.ndarray, mext: np.ndarray, mkind: np.ndarray,
               mactive: np.ndarray, out: np.ndarray) -> None:
    """Ranges of ``len(out)`` rays at ``phi + 2πk/N`` from ``(x, y)`` against the grid and the active
    movers, each capped at ``max_range``, written into ``out`` (metres)."""
    n = out.shape[0]
    m = mpos.shape[0]
    for k in range(n):
        a = phi + 2.0 * np.pi * k / n
        dx = np.cos(a)
        dy = np.sin(a)
        t = ray_grid(blocked, res, x, y, dx, dy, max_range)
        for j in range(m):
            if not mactive[j]:
                continue
            if mkind[j] == 0:
                tj = ray_circle(x, y, dx, dy, mpos[j, 0], mpos[j, 1], mext[j, 0])
            else:
                tj = ray_box(x, y, dx, dy, mpos[j, 0], mpos[j, 1], mang[j], mext[j, 0], mext[j, 1])
            if tj < t:
                t = tj
        out[k] = t


@njit(cache=True)
def ego_clearance(blocked: np.ndarray, res: float, x: float, y: float, phi: float, hl: float, hw: float,
                  mpos: np.ndarray, mang: np.ndarray, mext: np.ndarray, mkind: np.ndarray,
                  mactive: np.ndarray, cap: float) -> tuple[float, float]:
    """Exact distances (static, moving) from the ego rectangle to the blocked cells (and the map edge)
    and to the nearest active mover, each capped at ``cap`` metres."""
    ego = np.empty((4, 2))
    box_corners(x, y, phi, hl, hw, ego)
    d_static = box_obstacle_distance(blocked, res, x, y, phi, hl, hw, cap)
    d_moving = cap
    other = np.empty((4, 2))
    for j in range(mpos.shape[0]):
        if not mactive[j]:
            continue
        if mkind[j] == 0:
            d = poly_point_distance(ego, mpos[j, 0], mpos[j, 1]) - mext[j, 0]
            if d < 0.0:
                d = 0.0
        else:
            box_corners(mpos[j, 0], mpos[j, 1], mang[j], mext[j, 0], mext[j, 1], other)
            d = poly_distance(ego, other)
        if d < d_moving:
            d_moving = d
    return d_static, d_moving
