"""The fusion's global correction (paper §2.3): when the reference path is replanned from where
the car is.

* **Deviation** — the car has strayed more than ``replan_deviation`` m from the path.
* **Blocked** — the car has been held for ``blocked_timeout`` s: stopped with nothing admissible
  or a stop command (a parked or slow mover sitting on the path), or waiting at a stop line held
  by movers that stand still (a mover yielding to the car would otherwise wait for it, and it for
  the mover). The replan marks the movers within ``blocker_range`` as obstacles and is taken only
  as an acceptable detour (:meth:`planners.fusion.global_path.GlobalPath.acceptable_detour`).

The other replans belong to the gap acceptance (:mod:`planners.fusion.gap`) and the recovery
(:mod:`planners.fusion.recovery`).
"""

from __future__ import annotations

import numpy as np

from planners.dwa import DWAResult
from planners.fusion.config import FusionConfig
from planners.fusion.global_path import GlobalPath
from planners.fusion.masks import blockers_mask, movers_standing
from planners.obstacles import MovingObstacles


class ReplanTriggers:
    """The deviation and blocked triggers; ``blocked_time`` (s) is how long the car has been held."""

    def __init__(self, path: GlobalPath, config: FusionConfig, dt: float) -> None:
        self.path = path
        self.config = config
        self.dt = dt
        self.blocked_time = 0.0

    def reset(self) -> None:
        self.blocked_time = 0.0

    def check(self, state: np.ndarray, movers: MovingObstacles | None) -> str:
        """Replan if a trigger fires (the car tracked on the new path); returns the last trigger
        that replanned, ``"deviation"`` or ``"blocked"``, or ``""``."""
        cfg, path = self.config, self.path
        replanned = ""
        if path.deviation > cfg.replan_deviation:
            new = path.plan(state[:2], path.goal)
            if new is not None:
                path.adopt(new, state[:2])
                replanned = "deviation"
        if self.blocked_time >= cfg.blocked_timeout:
            self.blocked_time = 0.0
            new = path.detour(state, blockers_mask(path.grid, state, movers, cfg.blocker_range,
                                                   path.inflation))
            if new is not None:
                path.adopt(new, state[:2])
                replanned = "blocked"
        return replanned

    def observe(self, state: np.ndarray, result: DWAResult, stop: float | None,
                movers: MovingObstacles | None) -> None:
        """Count the time the car is held after the DWA chose ``result`` (a car waiting at a stop
        line for movers that drive is not held)."""
        stopped = abs(state[3]) < 0.05 and result.command[0] < 0.05
        waiting = (stop is not None and not result.braking
                   and not movers_standing(state, movers, self.config.blocker_range))
        held = (result.braking or stopped) and not waiting
        self.blocked_time = self.blocked_time + self.dt if held else 0.0
