"""``BJADWAPlanner``: the fused planner's control step, wiring the parts of :mod:`planners.fusion`."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from planners.dwa import ClassicDWA, DWAResult, ImprovedDWA, _DWABase
from planners.fusion.config import CLASSIC_FUSION, FusionConfig
from planners.fusion.gap import GapAcceptance
from planners.fusion.global_path import GlobalPath
from planners.fusion.recovery import Recovery
from planners.fusion.replanning import ReplanTriggers
from planners.grid import GridMap
from planners.obstacles import MovingObstacles
from planners.vehicle import VehicleParams


@dataclass
class FusionStep:
    """One control step of the fused planner: the command, the DWA's result, the local goal,
    the car's progress/deviation along the path and whether the path was replanned (and why)."""

    command: tuple[float, float]
    dwa: DWAResult | None
    target: np.ndarray
    progress: float
    deviation: float
    replanned: str = ""
    done: bool = False
    plan_ms: float = 0.0


class BJADWAPlanner:
    """BJA* + post-processing + improved DWA (paper §2.3), or any global method + any DWA.

    >>> planner = BJADWAPlanner(grid, VehicleParams(), dt=0.1)
    >>> planner.reset(state, goal)                 # plans the reference path
    >>> step = planner.step(state, movers)         # step.command = (v, δ)

    Its parts: ``path`` (:class:`~planners.fusion.global_path.GlobalPath`: global planning and
    the tracked reference), ``triggers``
    (:class:`~planners.fusion.replanning.ReplanTriggers`), ``gap``
    (:class:`~planners.fusion.gap.GapAcceptance`) and ``recovery``
    (:class:`~planners.fusion.recovery.Recovery`, with the recovery counters). ``classic()`` builds
    the "A* + DWA" baseline: A* (raw path, no post-processing) + classic DWA (:data:`CLASSIC_FUSION`).
    """

    def __init__(self, grid: GridMap, vehicle: VehicleParams | None = None,
                 dwa: _DWABase | None = None, config: FusionConfig | None = None,
                 dt: float = 0.1) -> None:
        if not isinstance(grid, GridMap):
            raise ValueError(f"BJADWAPlanner needs a planners.GridMap, got {type(grid).__name__}")
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"BJADWAPlanner: control period dt must be > 0, got {dt}")
        self.grid = grid
        self.vehicle = vehicle or VehicleParams()
        self.dwa = dwa or ImprovedDWA(self.vehicle)
        self.config = config or FusionConfig()
        self.dt = float(dt)
        self.path = GlobalPath(grid, self.vehicle, self.config)
        self.triggers = ReplanTriggers(self.path, self.config, self.dt)
        self.gap = GapAcceptance(self.path, self.vehicle, self.config, self.dt)
        self.recovery = Recovery(self.path, self.vehicle, self.config, self.dt)

    @classmethod
    def classic(cls, grid: GridMap, vehicle: VehicleParams | None = None, dt: float = 0.1,
                **config: object) -> BJADWAPlanner:
        """The "A* + DWA" baseline: raw A* path (no post-processing, elastic band or gap
        acceptance), classic (Fox et al.) DWA; ``config`` overrides :data:`CLASSIC_FUSION`."""
        vehicle = vehicle or VehicleParams()
        cfg = FusionConfig(**{**CLASSIC_FUSION, **config})  # type: ignore[arg-type]
        return cls(grid, vehicle, ClassicDWA(vehicle), cfg, dt)

    # ------------------------------------------------------------------ the episode
    def reset(self, state: np.ndarray, goal: np.ndarray, reference_path: np.ndarray | None = None,
              movers: MovingObstacles | None = None) -> None:
        """Start an episode: plan the reference path from ``state`` to ``goal`` (or use the one given);
        with ``movers`` (and ``conflict_check``) a path keeping out of their predicted sweeps is
        preferred when an acceptable one exists."""
        state = np.asarray(state, dtype=np.float64).reshape(5)
        self.path.start(goal)
        self.triggers.reset()
        self.gap.reset()
        self.recovery.reset()
        if reference_path is None:
            reference_path = self.path.plan(state[:2], self.goal)
            if reference_path is None:   # nothing connects: head straight for the goal
                reference_path = np.stack([state[:2], self.goal])
        self.path.set_reference(reference_path)
        self.gap.prefer_clear_start(state, movers)

    def step(self, state: np.ndarray, movers: MovingObstacles | None = None) -> FusionStep:
        """One control step: the command ``(v, δ)`` for the car in ``state`` among ``movers``."""
        t0 = time.perf_counter()
        cfg, path = self.config, self.path
        state = np.asarray(state, dtype=np.float64).reshape(5)
        if path.reference is None:
            raise ValueError("BJADWAPlanner.step called before reset(state, goal)")
        if np.hypot(*(state[:2] - self.goal)) <= cfg.goal_tolerance:
            return FusionStep((0.0, float(state[4])), None, self.goal.copy(), path.progress, 0.0,
                              done=True, plan_ms=(time.perf_counter() - t0) * 1e3)
        path.track(state[:2])
        replanned = self.triggers.check(state, movers)                 # global correction
        stop, rerouted = self.gap.step(state, movers)                  # gap acceptance
        replanned = "conflict" if rerouted else replanned
        ahead = self.dwa.config.horizon * self.vehicle.max_speed + cfg.lookahead   # beyond every rollout
        target = path.reference.point_at(path.progress + ahead)
        local, s_local = path.reference.stretch(path.progress - 0.5, path.progress + ahead + 1.0)
        result = self.dwa.control(state, self.grid, target, local, movers, self.goal, cfg.goal_tolerance,
                                  None if stop is None else stop - s_local)
        self.triggers.observe(state, result, stop, movers)
        command, rerouted = self.recovery.step(state, result, stop, movers)
        replanned = "recovery" if rerouted else replanned
        return FusionStep(command, result, target, path.progress, path.deviation, replanned,
                          plan_ms=(time.perf_counter() - t0) * 1e3)

    # ------------------------------------------------------------------ the global path
    def plan_reference(self, start_xy: np.ndarray, goal_xy: np.ndarray,
                       extra_blocked: np.ndarray | None = None) -> np.ndarray | None:
        """The reference path (world metres) from ``start_xy`` to ``goal_xy``; ``None`` if no path
        (:meth:`GlobalPath.plan <planners.fusion.global_path.GlobalPath.plan>`)."""
        return self.path.plan(start_xy, goal_xy, extra_blocked)

    def set_reference(self, path: np.ndarray) -> None:
        """Track ``path`` ((N, 2) metres) from now on."""
        self.path.set_reference(path)

    def point_at(self, s_query: float) -> np.ndarray:
        """The reference path's point at arc length ``s_query`` (clipped to the path)."""
        if self.path.reference is None:
            raise ValueError("BJADWAPlanner.point_at called before reset(state, goal)")
        return self.path.reference.point_at(s_query)

    @property
    def goal(self) -> np.ndarray:
        return self.path.goal

    @property
    def reference_path(self) -> np.ndarray:
        """The reference path being tracked, ``(N, 2)`` metres (empty before :meth:`reset`)."""
        ref = self.path.reference
        return np.empty((0, 2)) if ref is None else ref.points

    @property
    def progress(self) -> float:
        """The car's arc length along the reference path (m)."""
        return self.path.progress

    @property
    def replans(self) -> int:
        """References replaced since :meth:`reset` (every trigger)."""
        return self.path.replans

    @property
    def global_plan_ms(self) -> float:
        """Time spent in global planning since :meth:`reset` (ms)."""
        return self.path.plan_ms

    @property
    def stop_line(self) -> float | None:
        """Arc length of the current stop line (gap acceptance), or ``None``."""
        return self.gap.stop_line
