"""Recovery (ours): a stalled car backs up — or, without a reverse gear, drives on — and replans.

A car that has stood for ``recovery_timeout`` s with no stop line ahead (wedged at a corner it
cannot round: every forward rollout touches an obstacle) backs up — when its ``min_speed`` allows
reversing — along the admissible reverse rollout of the dynamic window that ends closest to its
path, lined up with it (or, already inside a safety margin, the one keeping the largest gap), for
``recovery_distance`` m, then replans:

1. **yield room** — when a mover that yields to the car stands head-on with the car in its way
   (each waits for the other), off that mover's whole patrol line, so the car makes room and the
   mover passes (``yield_room``);
2. **stuck breaker** — when it is stuck a second time where the last recovery started (the way
   ahead stays blocked: a mover patrolling the corridor, a corner it cannot round), with the next
   stretch of its path closed, so it takes another way round if there is one;
3. otherwise afresh from where it stands.

A car without a reverse gear that stands, with no mover near, although it could drive on (the
DWA's score has a local minimum there, typically at a corner of a raw path) drives on instead,
along the admissible forward rollout that ends closest to its path, for the same distance, then
replans (``forward_recovery``). All of the manoeuvre's state is in one :class:`Recovery`.
"""

from __future__ import annotations

import numpy as np

from planners.dwa import DWAResult
from planners.fusion.config import FusionConfig
from planners.fusion.global_path import GlobalPath
from planners.fusion.masks import capsule_mask, movers_near
from planners.geometry import wrap_angle
from planners.obstacles import MovingObstacles
from planners.prediction import yielding_in_way
from planners.vehicle import VehicleParams


def line_up_cost(ends: np.ndarray, path: np.ndarray) -> np.ndarray:
    """How far rollout end poses ``ends (n, 3)`` are from lying on ``path`` lined up with it: the
    distance to its nearest point plus the heading error against its tangent there (m + 0.3 m/rad)."""
    d = np.hypot(ends[:, None, 0] - path[None, :, 0], ends[:, None, 1] - path[None, :, 1])
    j = np.minimum(np.argmin(d, axis=1), len(path) - 2)
    tangent = np.arctan2(path[j + 1, 1] - path[j, 1], path[j + 1, 0] - path[j, 0])
    err = np.abs(wrap_angle(tangent - ends[:, 2]))
    return d[np.arange(len(ends)), j] + 0.3 * err


def forward_escape(result: DWAResult, path: np.ndarray | None = None) -> int | None:
    """Recovery of a car without a reverse gear, stalled although it could drive on (a local minimum
    of the DWA's score at a corner): the admissible forward command of at least half the fastest
    admissible speed whose rollout ends closest to ``path``, lined up with it
    (:func:`line_up_cost`; the fastest when ``path`` is ``None``), or ``None`` when no forward
    command is admissible (the car is boxed in, or waits for a mover: it stays)."""
    ahead = np.flatnonzero(result.admissible & (result.commands[:, 0] > 1e-6))
    if len(ahead) == 0:
        return None
    fastest = float(np.max(result.commands[ahead, 0]))
    ahead = ahead[result.commands[ahead, 0] >= 0.5 * fastest]
    if path is None or len(path) < 2:
        return int(ahead[np.argmax(result.commands[ahead, 0])])
    cost = line_up_cost(result.trajectories[ahead, -1, :3], path) - 1e-3 * result.commands[ahead, 0]
    return int(ahead[int(np.argmin(cost))])


def reverse_escape(result: DWAResult, path: np.ndarray) -> tuple[float, float] | None:
    """The admissible reverse command of the dynamic window whose rollout ends closest to ``path``,
    lined up with it; when none is admissible, the reverse command whose rollout keeps the largest
    gap if that gap is positive or no smaller than the standing car's; else ``None``."""
    reverse = result.commands[:, 0] < -1e-6
    back = np.flatnonzero(result.admissible & reverse)
    if len(back) == 0:
        # already inside a safety margin (every rollout "violates" it from the first instant):
        # back out along the reverse rollout keeping the largest gap, if it touches nothing or
        # (the car's discs already overlap a mover that stands by it) never comes closer than now
        gaps = np.where(reverse, result.clearance, -np.inf)
        k = int(np.argmax(gaps))
        if not (reverse[k] and (gaps[k] > 0.0 or gaps[k] >= result.clearance[-1] - 1e-9)):
            return None
        return float(result.commands[k, 0]), float(result.commands[k, 1])
    # back up decisively: only the reverse speeds of at least half the fastest admissible one
    # (the slowest samples end closest to where the car stands and would win the cost below,
    # so the car would creep back at a few cm/s and the manoeuvre would take ten times longer)
    fastest = float(np.min(result.commands[back, 0]))
    back = back[result.commands[back, 0] <= 0.5 * fastest]
    # back onto the reference path, lined up with it
    cost = (line_up_cost(result.trajectories[back, -1, :3], path)
            - 1e-3 * np.abs(result.commands[back, 0]))
    k = back[int(np.argmin(cost))]
    return float(result.commands[k, 0]), float(result.commands[k, 1])


class Recovery:
    """Stall detection, the escape manoeuvre and the replan after it, with all their state:
    ``stall_time`` (s the car has stood with no stop line), ``reversing`` (m still to go in the
    manoeuvre; 0 = driving normally), the counters ``recoveries``, ``yield_rooms`` and
    ``stuck_breaks`` (recovery replans that kept off a yielding mover's patrol line / closed the
    stretch ahead), and where the last run of recoveries started."""

    def __init__(self, path: GlobalPath, vehicle: VehicleParams, config: FusionConfig, dt: float) -> None:
        self.path = path
        self.vehicle = vehicle
        self.config = config
        self.dt = dt
        self.reset()

    def reset(self) -> None:
        self.stall_time = 0.0
        self.reversing = 0.0
        self.recoveries = 0
        self.yield_rooms = 0
        self.stuck_breaks = 0
        self._stuck_xy: np.ndarray | None = None
        self._stuck_count = 0

    def step(self, state: np.ndarray, result: DWAResult, stop: float | None,
             movers: MovingObstacles | None) -> tuple[tuple[float, float], bool]:
        """The command for this step — the DWA's, or the manoeuvre's while one runs — and whether
        the path was replanned at the manoeuvre's end."""
        cfg = self.config
        # stalled: (nearly) standing — a car dithering at a few cm/s back and forth counts too
        creeping = abs(state[3]) < cfg.stall_speed and result.command[0] < cfg.stall_speed
        self.stall_time = self.stall_time + self.dt if creeping and stop is None else 0.0
        if (self.reversing <= 0.0 and cfg.recovery_distance > 0 and self.stall_time >= cfg.recovery_timeout
                and self._can_escape(state, result, movers)):
            self._begin(state)
        if self.reversing <= 0.0:
            return result.command, False
        back = (reverse_escape(result, self.path.reference.points) if self.vehicle.min_speed < 0
                else self._forward_command(result))
        if back is None:
            self.reversing = 0.0
            return result.command, False
        self.reversing -= abs(float(state[3])) * self.dt + 1e-3
        if self.reversing > 0.0:
            return back, False
        self.reversing = 0.0                    # backed up: plan afresh from here
        return back, self._replan(state, movers)

    def _can_escape(self, state: np.ndarray, result: DWAResult, movers: MovingObstacles | None) -> bool:
        """A car with a reverse gear can always back up; without one it drives on only out of a
        static stall — a car held by movers (within ``blocker_range``) waits for them or replans
        round them (``blocked_timeout``)."""
        cfg = self.config
        return self.vehicle.min_speed < 0 or (
            cfg.forward_recovery and not movers_near(state, movers, cfg.blocker_range)
            and forward_escape(result) is not None)

    def _begin(self, state: np.ndarray) -> None:
        cfg = self.config
        self.reversing = cfg.recovery_distance
        self.recoveries += 1
        self.stall_time = 0.0
        # stuck again where the last recovery started: count it (the way ahead stays blocked)
        same = (self._stuck_xy is not None
                and float(np.hypot(*(state[:2] - self._stuck_xy))) <= cfg.stuck_radius)
        self._stuck_count = self._stuck_count + 1 if same else 1
        if not same:
            self._stuck_xy = state[:2].copy()

    def _forward_command(self, result: DWAResult) -> tuple[float, float] | None:
        """The recovery command of a car without a reverse gear (:func:`forward_escape`), or ``None``."""
        k = forward_escape(result, self.path.reference.points)
        return None if k is None else (float(result.commands[k, 0]), float(result.commands[k, 1]))

    def _replan(self, state: np.ndarray, movers: MovingObstacles | None) -> bool:
        """The replan at the manoeuvre's end: yield room, else stuck breaker, else afresh."""
        cfg, path = self.config, self.path
        # a yielding mover waits head-on for the car: keep off its patrol line
        new = self.around_patrol(state, movers) if cfg.yield_room else None
        self.yield_rooms += new is not None
        if new is None and 0 < cfg.stuck_recoveries <= self._stuck_count:
            # stuck at the same place again and again: try another way round, with the
            # stretch of the path ahead (``stuck_block`` m) closed
            new = self.around_stuck(state)
            self._stuck_count = 0 if new is not None else self._stuck_count
            self.stuck_breaks += new is not None
        if new is None:
            new = path.plan(state[:2], path.goal)
        if new is None:
            return False
        path.adopt(new)
        return True

    def around_stuck(self, state: np.ndarray) -> np.ndarray | None:
        """A path that avoids the next ``stuck_block`` m of the reference path (cells within half a
        cell of it, the car's own cell excepted), if one exists at most twice (+5 m) as long as what
        is left of the current one; else ``None``."""
        path = self.path
        s_from = path.progress + 0.5
        s_q = np.arange(s_from, min(s_from + self.config.stuck_block, path.reference.length), 0.25)
        if len(s_q) < 2:
            return None
        pts = path.reference.points_at(s_q)
        reach = np.full(len(pts) - 1, 0.5 * path.grid.resolution)
        mask = capsule_mask(path.grid, state, pts[:-1], pts[1:], reach)
        return path.detour_within(state, mask)

    def around_patrol(self, state: np.ndarray, movers: MovingObstacles | None) -> np.ndarray | None:
        """Make room for a yielding mover: when a mover that yields to the car (``movers.yields``) and
        patrols a known line (``movers.patrol_ends``) is within ``blocker_range`` with the car in its
        way, it waits for the car while the car waits for it (a standoff in a shared corridor). A path
        that keeps off the whole patrol line of every such mover (cells within its radius + half the
        car's width + ``conflict_lateral`` of the line, the car's own cell excepted), if one exists at
        most twice (+5 m) as long as what is left of the current one; else ``None``."""
        if movers is None or len(movers) == 0 or not movers.yields.any():
            return None
        half = (0.5 * self.vehicle.length, 0.5 * self.vehicle.width)
        in_way = yielding_in_way(movers, state, half)[0]
        near = np.hypot(*(movers.positions - state[:2]).T) - movers.radii <= self.config.blocker_range
        line = np.all(np.isfinite(movers.patrol_ends), axis=1)
        k = np.flatnonzero(in_way & near & line)
        if len(k) == 0:
            return None
        ends = movers.patrol_ends[k]
        reach = movers.radii[k] + 0.5 * self.vehicle.width + self.config.conflict_lateral
        grid = self.path.grid
        mask = capsule_mask(grid, state, ends[:, 0:2], ends[:, 2:4], reach)
        if mask is not None:               # the goal stays open (a patrol line may pass it)
            goal = grid.world_to_cell(self.path.goal)
            mask[goal[1], goal[0]] = False
        return self.path.detour_within(state, mask)
