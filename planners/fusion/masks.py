"""Cells to mark as obstacles for a replan: round the movers near the car, along the movers'
predicted sweeps, or along given segments (a stretch of path, a patrol line); the car's own cell
always stays open. And the movers near the car (within ``blocker_range``) that such replans are
about."""

from __future__ import annotations

import numpy as np

from planners.grid import GridMap
from planners.obstacles import MovingObstacles
from planners.prediction import mover_discs


def capsule_mask(grid: GridMap, state: np.ndarray, a: np.ndarray, b: np.ndarray,
                 reach: np.ndarray) -> np.ndarray | None:
    """Cells whose centre lies within ``reach[i]`` of segment ``a[i]``–``b[i]``, the car's own
    cell excepted; ``None`` when there are none."""
    res = grid.resolution
    mask = np.zeros(grid.shape, dtype=bool)
    for p, q, r in zip(a, b, reach, strict=True):
        lo = np.floor((np.minimum(p, q) - r) / res).astype(int)
        hi = np.floor((np.maximum(p, q) + r) / res).astype(int)
        lo = np.maximum(lo, 0)
        hi = np.minimum(hi, [grid.width - 1, grid.height - 1])
        if np.any(hi < lo):
            continue
        ys, xs = np.mgrid[lo[1]:hi[1] + 1, lo[0]:hi[0] + 1]
        cx, cy = (xs + 0.5) * res, (ys + 0.5) * res
        d = q - p
        l2 = float(d @ d)
        u = (np.zeros_like(cx) if l2 == 0
             else np.clip(((cx - p[0]) * d[0] + (cy - p[1]) * d[1]) / l2, 0, 1))
        near = np.hypot(cx - p[0] - u * d[0], cy - p[1] - u * d[1]) <= r
        mask[ys[near], xs[near]] = True
    car = grid.world_to_cell(state[:2])
    if grid.in_bounds(car):
        mask[car[1], car[0]] = False
    return mask if mask.any() else None


def sweep_mask(grid: GridMap, state: np.ndarray, movers: MovingObstacles | None, half_width: float,
               lateral: float, horizon: float) -> np.ndarray | None:
    """Cells within reach of the movers' constant-velocity sweeps over ``horizon`` s (disc radius +
    the car's ``half_width`` + ``lateral``), the car's own cell excepted."""
    pos, vel, rad = mover_discs(movers)
    if len(pos) == 0:
        return None
    reach = rad + half_width + lateral
    return capsule_mask(grid, state, pos, pos + vel * horizon, reach)


def near_discs(state: np.ndarray, movers: MovingObstacles | None,
               blocker_range: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The movers' discs (:func:`planners.prediction.mover_discs`: positions, velocities, radii)
    and which of them come within ``blocker_range`` of the car."""
    pos, vel, rad = mover_discs(movers)
    return pos, vel, rad, np.hypot(*(pos - state[:2]).T) - rad <= blocker_range


def movers_near(state: np.ndarray, movers: MovingObstacles | None, blocker_range: float) -> bool:
    """Some mover is within ``blocker_range`` of the car."""
    pos, _, _, near = near_discs(state, movers, blocker_range)
    return bool(len(pos)) and bool(np.any(near))


def movers_standing(state: np.ndarray, movers: MovingObstacles | None, blocker_range: float) -> bool:
    """Every mover within ``blocker_range`` of the car stands still (and there is one)."""
    pos, vel, _, near = near_discs(state, movers, blocker_range)
    if len(pos) == 0:
        return False
    return bool(near.any()) and bool(np.all(np.hypot(*vel[near].T) < 0.05))


def blockers_mask(grid: GridMap, state: np.ndarray, movers: MovingObstacles | None, blocker_range: float,
                  inflation: float) -> np.ndarray | None:
    """Cells covered by the movers within ``blocker_range`` of the car, inflated by ``inflation``
    (and half a cell); ``None`` when no mover is that near."""
    pos, _, rad, near = near_discs(state, movers, blocker_range)
    if len(pos) == 0 or not near.any():
        return None
    res = grid.resolution
    ys, xs = np.mgrid[0:grid.height, 0:grid.width]
    centres = np.stack([(xs + 0.5) * res, (ys + 0.5) * res], axis=-1)
    mask = np.zeros(grid.shape, dtype=bool)
    for p, r in zip(pos[near], rad[near], strict=True):
        mask |= np.hypot(*(centres - p).transpose(2, 0, 1)) <= r + inflation + 0.5 * res
    car = grid.world_to_cell(state[:2])
    if grid.in_bounds(car):
        mask[car[1], car[0]] = False
    return mask
