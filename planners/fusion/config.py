"""The fusion's parameters: :class:`FusionConfig` and the baseline's switches :data:`CLASSIC_FUSION`."""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from planners.api import METHODS


@dataclass(frozen=True)
class FusionConfig:
    """Parameters of :class:`planners.fusion.BJADWAPlanner` (distances in m, times in s), each
    documented below with the part it belongs to:

    * **global path** (:mod:`planners.fusion.global_path`): BJA* on the inflated grid, the
      post-processing and the elastic band;
    * **tracking**: the look-ahead along the path, the goal;
    * **replanning triggers** (:mod:`planners.fusion.replanning`): deviation, blocked;
    * **gap acceptance** (:mod:`planners.fusion.gap`): a stop line before a stretch a mover will
      occupy while the car would be there, and detours round the movers' sweeps;
    * **recovery** (:mod:`planners.fusion.recovery`): a stalled car backs up or drives on, then
      replans (yield room, stuck breaker).

    :data:`CLASSIC_FUSION` lists what the "A* + DWA" baseline turns off.
    """

    global_method: str = "bja_star"
    """Global path: a ``planners.METHODS`` name."""
    smoothing: bool = True
    """Global path: post-process the planner's path (key nodes, redundant nodes, Bézier corners)."""
    plan_inflation: float | None = None
    """Global path: grid inflation for global planning; ``None`` = half the car's width."""
    lookahead: float = 1.0
    """Tracking: the DWA's look-ahead point lies this far beyond the reach of its rollouts
    (``horizon × max_speed``) along the path, and each rollout's local goal this far beyond its
    end's projection."""
    replan_deviation: float = 1.0
    """Replanning: replan when the car strays further than this from the path."""
    blocked_timeout: float = 4.0
    """Replanning: replan, with the movers within ``blocker_range`` marked as obstacles, when the
    car has been held this long (nothing admissible or a stop command, or waiting at a stop line
    held by movers that stand still)."""
    blocker_range: float = 3.0
    """Replanning and recovery: movers this close to the car are the ones marked round a blocker,
    made room for (``yield_room``), and that keep a car without a reverse gear waiting."""
    goal_tolerance: float = 0.5
    """Tracking: the car stops within this distance of the goal."""
    conflict_check: bool = True
    """Gap acceptance on: check the path ahead against the movers' constant-velocity predictions."""
    conflict_horizon: float = 8.0
    """Gap acceptance: how far ahead in time the movers are predicted."""
    conflict_distance: float = 10.0
    """Gap acceptance: how much of the path ahead is checked."""
    conflict_lateral: float = 0.15
    """Gap acceptance: a path point is in conflict when a mover comes within its radius + half the
    car's width + this (also the reach of the sweeps and patrol lines marked for replans)."""
    conflict_time_buffer: float = 1.0
    """Gap acceptance: the car's stay at a point (driving at full speed to enter, at 70 % of it to
    leave) is widened by this on both sides."""
    stop_buffer: float = 0.3
    """Gap acceptance: the stop line stands this far before the first conflict — unless the car can
    no longer stop before it (it is committed and the DWA's own checks carry it through)."""
    conflict_replan_interval: float = 1.0
    """Gap acceptance: while a stop line stands, replan at most this often with the movers'
    predicted sweeps marked as obstacles (a path round them replaces the reference, otherwise the
    car waits)."""
    relax_clearance: float = 1.0
    """Global path: the elastic band pushes the reference path away from obstacles closer than this
    (:func:`planners.smoothing.relax_path`; 0 = off)."""
    sweep_horizon: float = 8.0
    """Gap acceptance: the movers' sweeps marked for a replan reach this far ahead in time."""
    recovery_timeout: float = 3.0
    """Recovery: starts after the car has stood this long with no stop line."""
    avoid_narrow: bool = True
    """Global path: plan first on the inflated grid with its one-cell passages closed
    (:func:`planners.fusion.global_path.narrow_cells`) and take that path if it is at most 1.5x
    (+2 cells) as long as the shortest (a car with a turning radius near the cell size cannot
    enter them round a corner)."""
    recovery_distance: float = 0.6
    """Recovery: a car with a reverse gear (``min_speed < 0``) backs up this far, one without
    drives on this far (``forward_recovery``), then replans; 0 turns recovery off."""
    stuck_recoveries: int = 2
    """Recovery, stuck breaker: when a recovery starts for this many times in a row within
    ``stuck_radius`` of where the previous one started (the way ahead stays blocked — typically by
    a mover patrolling the corridor ahead, or a corner the car cannot round), the replan closes the
    next ``stuck_block`` of the path; 0 turns it off."""
    stall_speed: float = 0.05
    """Recovery: below this speed the car counts as standing (a car dithering back and forth at a
    few cm/s is stalled too)."""
    stuck_block: float = 5.0
    """Recovery, stuck breaker: the length of path ahead closed, so the car takes another way round
    if there is one at most twice (+5 m) as long."""
    stuck_radius: float = 1.5
    """Recovery, stuck breaker: recoveries starting this close together count as the same place."""
    yield_room: bool = True
    """Recovery: the replan after backing up first keeps off the patrol line
    (``MovingObstacles.patrol_ends``) of every mover that yields to the car
    (``MovingObstacles.yields``), is within ``blocker_range`` and has the car in its way, if such a
    path is at most twice (+5 m) as long."""
    jump_links: bool = False
    """Global path: let a BJA* global method use its jump links (:mod:`planners.search.bja_star`).
    Off for the car: such a step may pass closer to a corner of the inflated grid than any
    24-neighbourhood move, and on the Oncoming road it keeps the reference on the S→G line."""
    forward_recovery: bool = True
    """Recovery: a car without a reverse gear (``min_speed >= 0``) that stands with no mover within
    ``blocker_range`` although some forward command is admissible (a local minimum of the DWA's
    score, typically at a corner of the path) drives on along the admissible forward rollout that
    ends closest to the path, lined up with it."""
    straighten: bool = False
    """Global path: let a BJA* global method reduce its path to key nodes by line of sight
    (:mod:`planners.search.straighten`). Off for the car: the post-processing removes the redundant
    nodes itself with the car's clearance checked, which a plain line of sight does not."""
    bja_weight: float = 1.1
    """Global path: the adaptive weight w of a BJA* global method's fast mode for the car (BJA*'s
    own default is greedier, for speed on large maps)."""

    def __post_init__(self) -> None:
        if self.global_method not in METHODS:
            raise ValueError(
                f"FusionConfig.global_method: unknown planning method {self.global_method!r}; "
                f"choose one of {sorted(METHODS)}")
        for f in fields(self):
            val = getattr(self, f.name)
            if isinstance(val, (bool, str)) or val is None:
                continue
            if not (np.isfinite(val) and val >= 0):
                raise ValueError(f"FusionConfig.{f.name} must be finite and >= 0, got {val}")
        for key in ("lookahead", "replan_deviation", "blocked_timeout"):
            if getattr(self, key) <= 0:
                raise ValueError(f"FusionConfig.{key} must be > 0, got {getattr(self, key)}")


#: What the "A* + DWA" baseline turns off in :class:`FusionConfig` — the differences the paper names
#: on the global side: traditional A* (8-neighbourhood) instead of BJA*, its raw path (no
#: post-processing, no elastic band), and no gap acceptance (it predicts the movers, which the
#: classic DWA does not). Everything else is shared with the expert.
CLASSIC_FUSION: dict[str, object] = {"global_method": "astar", "smoothing": False, "relax_clearance": 0.0,
                                     "conflict_check": False}
