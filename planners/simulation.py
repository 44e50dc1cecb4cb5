"""Planner-in-the-loop simulation without Gymnasium: a grid, moving discs, and a car driven by a
:class:`planners.fusion.BJADWAPlanner` (or anything with its ``reset``/``step``).

The car is integrated with :func:`planners.vehicle.step_state` (as in the env). Discs move at
constant velocity and bounce off blocked cells and the map border (they pass through each other
and do not react to the car). A collision is the car's rectangle overlapping a blocked cell, the
outside of the map, or a disc — tested exactly (separating axes for rectangle vs square, closest
point for rectangle vs disc).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from planners.collision import rect_disc_gap, rect_hits_static
from planners.dwa import static_distance
from planners.fusion import BJADWAPlanner
from planners.grid import GridMap
from planners.obstacles import MovingObstacles
from planners.vehicle import VehicleParams, step_state


@dataclass
class MovingDiscs:
    """Discs moving at constant velocity that bounce off static obstacles (world metres, m/s)."""

    positions: np.ndarray
    velocities: np.ndarray
    radii: np.ndarray

    def __post_init__(self) -> None:
        self.positions = np.array(self.positions, dtype=np.float64).reshape(-1, 2)
        m = len(self.positions)
        self.velocities = np.array(self.velocities, dtype=np.float64).reshape(m, 2)
        self.radii = np.array(self.radii, dtype=np.float64).reshape(m)
        if not (np.all(np.isfinite(self.positions)) and np.all(np.isfinite(self.velocities))):
            raise ValueError("MovingDiscs: positions and velocities must be finite")
        if np.any(self.radii <= 0):
            raise ValueError("MovingDiscs: radii must be > 0")

    def __len__(self) -> int:
        return len(self.positions)

    def snapshot(self) -> MovingObstacles:
        """What a planner sees now."""
        return MovingObstacles(self.positions.copy(), self.velocities.copy(), self.radii.copy())

    def step(self, grid: GridMap, dt: float) -> None:
        """Advance by ``dt``; a disc that would hit an obstacle reflects its velocity instead."""
        _move_discs(self.positions, self.velocities, self.radii, grid.blocked, float(grid.resolution),
                    grid.clearance, float(dt))


@njit(cache=True)
def _move_discs(pos, vel, rad, blocked, res, clearance, dt):
    for m in range(pos.shape[0]):
        for attempt in range(4):
            vx = vel[m, 0] * (-1.0 if attempt & 1 else 1.0)
            vy = vel[m, 1] * (-1.0 if attempt & 2 else 1.0)
            nx = pos[m, 0] + vx * dt
            ny = pos[m, 1] + vy * dt
            d, _ = static_distance(blocked, res, clearance, nx, ny, rad[m] + 0.1)
            if d > rad[m]:
                pos[m, 0] = nx
                pos[m, 1] = ny
                vel[m, 0] = vx
                vel[m, 1] = vy
                break


@dataclass
class SimulationResult:
    """Trajectory and outcome of one simulated episode.

    ``states (T+1, 5)``, ``commands (T, 2)``, ``times (T+1,)``, ``mover_positions (T+1, M, 2)``,
    ``plan_ms (T,)`` (planner time per step), ``reference_path (N, 2)``; ``success`` (goal reached
    without collision), ``collision`` ("none" | "static" | "moving"), ``collision_ego_moving``,
    ``replans``.
    """

    states: np.ndarray
    commands: np.ndarray
    times: np.ndarray
    mover_positions: np.ndarray
    plan_ms: np.ndarray
    reference_path: np.ndarray
    success: bool
    collision: str = "none"
    collision_ego_moving: bool = False
    replans: int = 0
    info: dict = field(default_factory=dict)

    @property
    def steps(self) -> int:
        return len(self.commands)

    @property
    def time_to_goal(self) -> float:
        return float(self.times[-1]) if self.success else float("nan")


def simulate(grid: GridMap, start: np.ndarray, goal: np.ndarray, movers: MovingDiscs | None = None,
             planner: BJADWAPlanner | None = None, vehicle: VehicleParams | None = None,
             dt: float = 0.1, max_time: float = 60.0) -> SimulationResult:
    """Drive from ``start`` (``(x, y, φ)`` or a full ``(x, y, φ, v, δ)`` state) to ``goal`` (m).

    The episode ends on reaching the goal (within the planner's ``goal_tolerance``), on a
    collision, or after ``max_time`` s. ``movers`` is advanced in place.
    """
    vehicle = vehicle or (planner.vehicle if planner is not None else VehicleParams())
    planner = planner or BJADWAPlanner(grid, vehicle, dt=dt)
    start = np.asarray(start, dtype=np.float64).ravel()
    if start.size not in (3, 5) or not np.all(np.isfinite(start)):
        raise ValueError(f"simulate: start must be finite (x, y, phi) or (x, y, phi, v, delta), got {start}")
    state = np.zeros(5)
    state[:start.size] = start
    goal = np.asarray(goal, dtype=np.float64).reshape(2)
    for what, p in (("start", state[:2]), ("goal", goal)):
        cell = grid.world_to_cell(p)
        if not grid.is_free(cell):
            raise ValueError(f"simulate: {what} {tuple(p)} lies in blocked or outside cell {tuple(cell)}")
    movers = movers if movers is not None else MovingDiscs(np.empty((0, 2)), np.empty((0, 2)), np.empty(0))
    limits = vehicle.as_array()
    hl, hw = 0.5 * vehicle.length, 0.5 * vehicle.width
    planner.reset(state, goal)
    n_steps = int(np.ceil(max_time / dt))
    states = [state.copy()]
    mpos = [movers.positions.copy()]
    commands, plan_ms = [], []
    collision, moving, success = "none", False, False
    for _ in range(n_steps):
        t0 = time.perf_counter()
        out = planner.step(state, movers.snapshot())
        plan_ms.append((time.perf_counter() - t0) * 1e3)
        if out.done:
            success = True
            plan_ms.pop()
            break
        commands.append(out.command)
        step_state(state, out.command[0], out.command[1], limits, dt, state)
        movers.step(grid, dt)
        states.append(state.copy())
        mpos.append(movers.positions.copy())
        if rect_hits_static(state[0], state[1], state[2], hl, hw, grid.blocked, grid.resolution):
            collision = "static"
        else:
            for q, r in zip(movers.positions, movers.radii, strict=True):
                if rect_disc_gap(state[0], state[1], state[2], hl, hw, q[0], q[1], r) < 0.0:
                    collision = "moving"
                    break
        if collision != "none":
            moving = abs(state[3]) > 1e-3
            break
    return SimulationResult(
        states=np.array(states), commands=np.array(commands, dtype=np.float64).reshape(-1, 2),
        times=np.arange(len(states)) * dt, mover_positions=np.array(mpos),
        plan_ms=np.array(plan_ms), reference_path=planner.reference_path.copy(),
        success=success and collision == "none", collision=collision, collision_ego_moving=moving,
        replans=planner.replans)
