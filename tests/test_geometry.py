"""The geometry core (planners.geometry): angles, polylines, distances to blocked cells, shapes —
each against a brute-force computation of this file."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planners.geometry import (
    arc_lengths,
    bilinear,
    box_corners,
    box_obstacle_distance,
    point_at,
    point_obstacle_distance,
    points_at,
    poly_distance,
    poly_point_distance,
    project_onto_polyline,
    segment_obstacle_distance,
    wrap_angle,
)
from planners.grid import GridMap


def test_wrap_angle_range_scalars_and_arrays_agree():
    a = np.concatenate([np.linspace(-30.0, 30.0, 2001), np.arange(-6, 7) * np.pi])
    w = wrap_angle(a)
    assert np.all((w >= -np.pi) & (w < np.pi))
    assert np.allclose(np.cos(w), np.cos(a)) and np.allclose(np.sin(w), np.sin(a))
    assert np.array_equal(w, np.array([wrap_angle(float(x)) for x in a]))
    assert wrap_angle(np.pi) == -np.pi and wrap_angle(0.25) == 0.25


def _brute_projection(path: np.ndarray, x: float, y: float) -> tuple[float, float]:
    """(distance, arc length) of the nearest of 2001 samples per segment."""
    best = (np.inf, 0.0)
    cum = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])
    for i in range(len(path) - 1):
        t = np.linspace(0.0, 1.0, 2001)
        q = path[i] + t[:, None] * (path[i + 1] - path[i])
        d = np.hypot(q[:, 0] - x, q[:, 1] - y)
        k = int(np.argmin(d))
        if d[k] < best[0]:
            best = (float(d[k]), float(cum[i] + t[k] * (cum[i + 1] - cum[i])))
    return best


@pytest.mark.parametrize("seed", range(4))
def test_projection_and_point_at_against_sampling(seed):
    rng = np.random.default_rng(seed)
    path = np.cumsum(rng.normal(0.0, 1.0, (12, 2)), axis=0)
    cum = arc_lengths(path)
    assert cum[0] == 0.0 and np.allclose(np.diff(cum), np.hypot(*np.diff(path, axis=0).T))
    for x, y in rng.normal(0.0, 3.0, (20, 2)):
        k, s, lateral, heading, qx, qy = project_onto_polyline(path, cum, x, y, 0, len(path))
        d, s_brute = _brute_projection(path, x, y)
        assert np.hypot(qx - x, qy - y) <= d + 1e-9
        assert np.hypot(qx - x, qy - y) == pytest.approx(d, abs=5e-3)
        assert np.allclose(point_at(path, cum, s), (qx, qy))             # the point at its own s
        seg = path[k + 1] - path[k]
        assert heading == pytest.approx(np.arctan2(seg[1], seg[0]))
        # the lateral offset is the signed distance to the segment's line (+ left)
        rel = np.array([x, y]) - path[k]
        assert lateral == pytest.approx((seg[0] * rel[1] - seg[1] * rel[0]) / np.hypot(*seg))
    s = rng.uniform(-1.0, cum[-1] + 1.0, 50)
    pts = points_at(path, cum, s)
    ref = np.stack([np.interp(s, cum, path[:, 0]), np.interp(s, cum, path[:, 1])], axis=1)
    assert np.allclose(pts, ref)


def _projection_by_length(path, cum, x, y):
    """The env's floating-point order of the projection, in plain Python: ``u`` over ``l·l`` with
    ``l = √l²``, ``s = cum[i] + u·l``."""
    best, out = math.inf, None
    for i in range(len(path) - 1):
        ax, ay = float(path[i, 0]), float(path[i, 1])
        ex, ey = float(path[i + 1, 0]) - ax, float(path[i + 1, 1]) - ay
        length = math.sqrt(ex * ex + ey * ey)
        if length == 0.0:
            continue
        u = min(1.0, max(0.0, ((x - ax) * ex + (y - ay) * ey) / (length * length)))
        qx, qy = ax + u * ex, ay + u * ey
        d2 = (x - qx) ** 2 + (y - qy) ** 2
        if d2 < best:
            best = d2
            out = (i, float(cum[i]) + u * length, (ex * (y - ay) - ey * (x - ax)) / length)
    return out


@pytest.mark.parametrize("seed", range(3))
def test_projection_orders_agree_and_by_length_is_the_envs(seed):
    rng = np.random.default_rng(seed)
    path = np.cumsum(rng.normal(0.0, 1.0, (15, 2)), axis=0)
    path[5] = path[4]                                   # a zero-length segment
    cum = arc_lengths(path)
    exact_s = 0
    for x, y in rng.normal(0.0, 3.0, (40, 2)):
        a = project_onto_polyline(path, cum, x, y, 0, len(path))
        b = project_onto_polyline(path, cum, x, y, 0, len(path), True)
        assert a[0] == b[0]
        assert b[1] == pytest.approx(a[1], abs=1e-12) and b[2] == pytest.approx(a[2], abs=1e-12)
        # bit for bit the env's order (the one its rewards and observations were always computed in)
        assert (b[0], b[1], b[2]) == _projection_by_length(path, cum, float(x), float(y))
        exact_s += a[1] == b[1]
    assert exact_s < 40                                 # the two orders are not the same arithmetic


def test_projection_window_and_zero_length_segments():
    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    cum = arc_lengths(path)
    # near the last segment, but only the first two may be searched
    k, s, *_ = project_onto_polyline(path, cum, 0.2, 0.9, 0, 2)
    assert k == 0 and s == pytest.approx(0.2)
    assert project_onto_polyline(path, cum, 0.2, 0.9, 0, 4)[0] == 3
    assert project_onto_polyline(path, cum, 3.0, 3.0, 1, 2)[0] == -1        # only the zero-length one


def test_bilinear_reproduces_a_linear_field_between_the_centres_and_clamps_outside():
    ys, xs = np.mgrid[0:6, 0:8]
    values = 2.0 * xs - 3.0 * ys + 1.0                     # at the centres ((x + 0.5) r, (y + 0.5) r)
    r = 0.5
    for x, y in np.random.default_rng(0).uniform([0.25, 0.25], [3.75, 2.75], (30, 2)):
        assert bilinear(values, r, x, y) == pytest.approx(2.0 * (x / r - 0.5) - 3.0 * (y / r - 0.5) + 1.0)
    assert bilinear(values, r, -5.0, -5.0) == values[0, 0]
    assert bilinear(values, r, 50.0, 50.0) == values[-1, -1]


def _blocked_distance_brute(blocked: np.ndarray, res: float, x: float, y: float) -> float:
    h, w = blocked.shape
    best = max(0.0, min(x, y, w * res - x, h * res - y))
    for cy, cx in zip(*np.nonzero(blocked), strict=True):
        dx = max(cx * res - x, 0.0, x - (cx + 1) * res)
        dy = max(cy * res - y, 0.0, y - (cy + 1) * res)
        best = min(best, float(np.hypot(dx, dy)))
    return best


@pytest.mark.parametrize("seed", range(3))
def test_point_and_segment_distances_to_blocked_cells(seed):
    rng = np.random.default_rng(seed)
    grid = GridMap(rng.random((14, 18)) < 0.15, 0.5)
    empty = np.empty((0, 0))
    for x, y in rng.uniform(0.0, 1.0, (60, 2)) * grid.extent:
        want = min(_blocked_distance_brute(grid.blocked, 0.5, x, y), 1.2)
        with_field = point_obstacle_distance(grid.blocked, grid.clearance, x, y, 0.5, 1.2)
        scanned = point_obstacle_distance(grid.blocked, empty, x, y, 0.5, 1.2)
        assert with_field == pytest.approx(want, abs=1e-12) and scanned == pytest.approx(want, abs=1e-12)
    for _ in range(20):
        (ax, ay), (bx, by) = rng.uniform(0.0, 1.0, (2, 2)) * grid.extent
        t = np.linspace(0.0, 1.0, 400)
        sampled = min(_blocked_distance_brute(grid.blocked, 0.5, ax + u * (bx - ax), ay + u * (by - ay))
                      for u in t)
        d = segment_obstacle_distance(grid.blocked, ax, ay, bx, by, 0.5, 2.0)
        assert d <= min(sampled, 2.0) + 1e-12
        assert d >= min(sampled, 2.0) - np.hypot(bx - ax, by - ay) / 399


def test_box_shapes_and_distances():
    out = np.empty((4, 2))
    box_corners(1.0, 2.0, np.pi / 2, 0.5, 0.25, out)
    assert np.allclose(out, [[0.75, 2.5], [0.75, 1.5], [1.25, 1.5], [1.25, 2.5]])
    other = np.empty((4, 2))
    box_corners(3.0, 2.0, 0.0, 0.5, 0.5, other)
    assert poly_distance(out, other) == pytest.approx(1.25)
    assert poly_point_distance(out, 1.0, 2.0) == 0.0
    assert poly_point_distance(out, 1.0, 4.0) == pytest.approx(1.5)
    blocked = np.zeros((10, 10), bool)
    blocked[4, 6] = True                                   # the square [3, 3.5] x [2, 2.5] at 0.5 m
    # the box x in [2.25, 2.75], y in [2, 3]: 0.25 m from the cell, 2 m from the map's edge
    assert box_obstacle_distance(blocked, 0.5, 2.5, 2.5, np.pi / 2, 0.5, 0.25, 5.0) == pytest.approx(0.25)
    assert box_obstacle_distance(blocked, 0.5, 2.5, 2.5, np.pi / 2, 0.5, 0.25, 0.1) == 0.1     # capped
    assert box_obstacle_distance(blocked, 0.5, 3.0, 2.5, 0.0, 0.3, 0.3, 5.0) == 0.0            # overlaps it
    assert box_obstacle_distance(blocked, 0.5, 0.1, 2.5, 0.0, 0.3, 0.3, 5.0) == 0.0            # off the map
