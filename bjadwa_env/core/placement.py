"""Random placement: start/goal cells and the movers' patrol lines, all checked against the grid.

Clearances are :func:`planners.geometry.point_obstacle_distance`, the exact distance from a point
to the nearest blocked cell square (or the map's outside); a disc of radius ``r`` moving along a
segment is accepted when the clearance at samples spaced ``h = r/4`` apart is at least ``r + h/2``
(between two samples the centre is within ``h/2`` of one of them, so the disc never touches a
blocked cell).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from bjadwa_env.core.geometry import ray_grid
from planners.geometry import point_obstacle_distance, point_segment_distance
from planners.grid import GridCache, GridMap


@njit(cache=True)
def disc_path_clear(blocked: np.ndarray, res: float, x0: float, y0: float, x1: float, y1: float,
                    r: float) -> bool:
    """True if a disc of radius ``r`` sweeping from ``(x0, y0)`` to ``(x1, y1)`` touches no blocked cell."""
    h = r / 4.0
    length = np.sqrt((x1 - x0) ** 2 + (y1 - y0) ** 2)
    n = int(np.ceil(length / h)) + 1
    scan = np.empty((0, 0))
    for i in range(n + 1):
        t = min(1.0, i / n)
        px, py = x0 + t * (x1 - x0), y0 + t * (y1 - y0)
        if point_obstacle_distance(blocked, scan, px, py, res, r + h) < r + 0.5 * h:
            return False
    return True


@njit(cache=True)
def _free_cells(blocked: np.ndarray, res: float, radius: float) -> np.ndarray:
    h, w = blocked.shape
    out = np.empty((h * w, 2), dtype=np.int64)
    n = 0
    scan = np.empty((0, 0))
    for y in range(h):
        for x in range(w):
            if not blocked[y, x] and point_obstacle_distance(blocked, scan, (x + 0.5) * res, (y + 0.5) * res,
                                                             res, radius + 1e-9) >= radius:
                out[n, 0] = x
                out[n, 1] = y
                n += 1
    return out[:n].copy()


#: grid -> {radius: free cells}; weak (an entry dies with its grid), at most FREE_CACHE_GRIDS grids
FREE_CACHE_GRIDS = 8
_FREE_CACHE = GridCache(FREE_CACHE_GRIDS)


def free_cells(grid: GridMap, radius: float) -> np.ndarray:
    """Cells ``(K, 2)`` ``(x, y)`` whose centre has at least ``radius`` of exact clearance (cached per
    grid object and radius; ``planners.grid.release_caches`` drops them)."""
    radius = float(radius)
    return _FREE_CACHE.get(grid, radius, lambda: _free_cells(grid.blocked, grid.resolution, radius))


def random_endpoints(grid: GridMap, rng: np.random.Generator, radius: float, min_distance: float,
                     tries: int = 200, max_distance: float = np.inf,
                     allowed: np.ndarray | None = None) -> tuple[tuple[int, int], tuple[int, int]]:
    """A random start and goal cell, both with ``radius`` clearance (and, given the ``(H, W)`` mask
    ``allowed``, inside it), between ``min_distance`` and ``max_distance`` apart (straight line,
    metres). Reachability is checked by the caller with the planner."""
    cells = free_cells(grid, radius)
    if allowed is not None:
        cells = cells[allowed[cells[:, 1], cells[:, 0]]]
    if len(cells) < 2:
        raise ValueError(f"map {grid.name!r} has fewer than two cells where the car fits (its circumscribing "
                         f"radius {radius:.3g} m, from the config keys 'vehicle.length' and 'vehicle.width'; "
                         f"cells of {grid.resolution} m, 'resolution')")
    for _ in range(tries):
        if np.isinf(max_distance):
            i, j = rng.choice(len(cells), size=2, replace=False)
            if np.hypot(*(cells[i] - cells[j])) * grid.resolution < min_distance:
                continue
        else:   # the goal uniformly among the cells in the distance window around the start
            i = int(rng.integers(len(cells)))
            d = np.hypot(*(cells - cells[i]).T) * grid.resolution
            window = np.flatnonzero((d >= min_distance) & (d <= max_distance))
            if len(window) == 0:
                continue
            j = int(window[rng.integers(len(window))])
        return (int(cells[i, 0]), int(cells[i, 1])), (int(cells[j, 0]), int(cells[j, 1]))
    span = f"at least {min_distance} m" if np.isinf(max_distance) else f"{min_distance}-{max_distance} m"
    where = " in the drivable region" if allowed is not None else ""
    w, h = grid.extent
    raise ValueError(f"map {grid.name!r} ({w:g} m x {h:g} m at 'resolution' {grid.resolution} m): no "
                     f"start/goal pair {span} apart found{where}; lower 'min_goal_distance'"
                     + ("" if np.isinf(max_distance) else " or raise 'max_goal_distance'"))


def patrol_lanes(grid: GridMap, rng: np.random.Generator, n: int, radius: float,
                 length_range: tuple[float, float], avoid: list[np.ndarray], avoid_distance: float,
                 tries: int = 100) -> list[tuple[float, float, float, float]]:
    """Up to ``n`` straight patrol lines ``(x0, y0, x1, y1)`` of random heading for discs of ``radius``:
    free of obstacles for the disc and at least ``avoid_distance`` from each point in ``avoid``."""
    res = grid.resolution
    cells = free_cells(grid, radius)
    lanes: list[tuple[float, float, float, float]] = []
    if len(cells) == 0:
        return lanes
    offsets = np.linspace(-radius, radius, 5)
    for _ in range(n):
        for _ in range(tries):
            c = (cells[rng.integers(len(cells))] + 0.5) * res
            theta = rng.uniform(-np.pi, np.pi)
            want = rng.uniform(*length_range)
            u = np.array([np.cos(theta), np.sin(theta)])
            reach = _line_reach(grid.blocked, res, c[0], c[1], u[0], u[1], offsets, want, radius)
            back = min(reach[1], 0.5 * want)
            fwd = min(reach[0], want - back)
            back = min(reach[1], want - fwd)
            if fwd + back < length_range[0]:
                continue
            a = c - back * u
            b = c + fwd * u
            near = (point_segment_distance(p[0], p[1], a[0], a[1], b[0], b[1]) for p in avoid)
            if any(d < avoid_distance for d in near):
                continue
            if not disc_path_clear(grid.blocked, res, a[0], a[1], b[0], b[1], radius):
                continue
            lanes.append((float(a[0]), float(a[1]), float(b[0]), float(b[1])))
            break
        else:
            break           # no room for this mover after all its tries: none for the next either
    return lanes


@njit(cache=True)
def _line_reach(blocked: np.ndarray, res: float, cx: float, cy: float, ux: float, uy: float,
                offsets: np.ndarray, want: float, radius: float) -> tuple[float, float]:
    """How far (m, up to ``want``) a disc of ``radius`` centred at ``(cx, cy)`` can go along ``+u``
    and ``-u``: rays from the points ``offsets`` across the line, less the radius and a quarter cell."""
    out = np.empty(2)
    for k in range(2):
        sign = 1.0 if k == 0 else -1.0
        t = want
        for off in offsets:
            t = min(t, ray_grid(blocked, res, cx + off * -uy, cy + off * ux, sign * ux, sign * uy, want))
        out[k] = max(0.0, t - radius - 0.25 * res)
    return out[0], out[1]


#: movers start at least this far apart (m, between footprints)
MOVER_START_GAP = 0.1
#: draws of a new start point along its patrol line for a mover that starts too close to another
SEPARATE_TRIES = 50


def separate_movers(traffic, rng: np.random.Generator, gap: float = MOVER_START_GAP,
                    tries: int = SEPARATE_TRIES) -> int:
    """Keep every pair of the placed patrol movers at least ``gap`` apart (their circumscribing
    discs): a mover too close to an earlier one gets a new random point of its own patrol line
    (same heading and speed), the first free one of ``tries`` draws, and is left out (made
    inactive) if none is free. A layout with no close pair draws nothing, so it stays as it was.
    Returns the number of movers left out."""
    active = np.flatnonzero(traffic.active)
    if len(active) < 2:
        return 0
    radii = traffic.radii()
    kept = np.zeros(len(traffic), dtype=np.bool_)
    dropped = 0
    for i in active:
        if _first_clear(traffic.pos[i:i + 1], radii[i], traffic.pos, radii, kept, gap) == 0:
            kept[i] = True
            continue
        ln = traffic.lane[i]
        cand = rng.uniform(0.0, traffic.lanes.length[ln], size=tries)
        points = traffic.lanes.p0[ln] + cand[:, None] * traffic.lanes.u[ln]
        k = _first_clear(points, radii[i], traffic.pos, radii, kept, gap)
        if k >= 0:
            traffic.place(i, cand[k], traffic.speed[i], traffic.v_des[i], traffic.dirn[i])
            kept[i] = True
        else:
            traffic.remove(i)
            dropped += 1
    return dropped


@njit(cache=True)
def _first_clear(points: np.ndarray, r: float, pos: np.ndarray, radii: np.ndarray, kept: np.ndarray,
                 gap: float) -> int:
    """Index of the first of ``points`` at least ``r + radii[j] + gap`` from every kept mover j; -1."""
    for k in range(points.shape[0]):
        ok = True
        for j in range(pos.shape[0]):
            if kept[j] and np.hypot(pos[j, 0] - points[k, 0], pos[j, 1] - points[k, 1]) < r + radii[j] + gap:
                ok = False
                break
        if ok:
            return k
    return -1
