"""The paper's fusion of global planning and the DWA (§2.3, Fig. 6): ``BJADWAPlanner``.

1. **Global path.** BJA* (``planners.plan(..., method="bja_star")``) on the grid inflated by half
   the car's width (falling back to the raw grid when the inflated one disconnects start and
   goal; a way round one-cell passages is preferred when it is not much longer), then
   post-processing (key nodes, redundant-node removal, cubic Bézier corners:
   ``planners.smoothing.smooth_path``) into the reference path, a world polyline in metres.
2. **Local tracking.** Each control step the car is projected onto the reference path (its
   progress ``s`` only moves forward, within a window), and the DWA gets the stretch of path
   ahead (for the path tangent θ_p of Eq. 10 and each rollout's local goal, a point ``lookahead``
   beyond the projection of the rollout's end — Eq. 11's θ_g, and the classic DWA's heading goal)
   and the look-ahead point at ``s + horizon·v_max + lookahead`` (beyond every rollout).
3. **Gap acceptance.** Before the car enters a stretch of the path that a mover will occupy while
   the car would be there (constant-velocity prediction over several seconds — longer than the
   DWA's horizon), it gets a stop line in front of that stretch and waits: the stop-and-wait of
   the paper's oncoming-car scenario, and waiting for a gap when crossing traffic.
4. **Global correction.** The reference path is replanned from the car's position when the car
   strays more than ``replan_deviation`` m from it, and — with the blocking movers marked as
   obstacles — when the car has been stopped with nothing admissible (or a stop command) for
   ``blocked_timeout`` s (a parked or slow mover sitting on the path) — or waiting at a stop line
   held by movers that stand still (a mover yielding to the car would otherwise wait for it, and
   it for the mover).
5. **Recovery.** A car that has stood for ``recovery_timeout`` s with no stop line ahead (wedged
   at a corner it cannot round: every forward rollout touches an obstacle) backs up — when its
   ``min_speed`` allows reversing — along the admissible reverse rollout of the dynamic window that
   turns it most towards the look-ahead point (or, already inside a safety margin, the one keeping
   the largest gap), for ``recovery_distance`` m, then replans — and when it is stuck a second time
   where the last recovery started (the way ahead stays blocked: a mover patrolling the corridor,
   a corner it cannot round), it replans with the next stretch of its path closed, so it takes
   another way round if there is one (the stuck breaker). A car without a reverse gear that stands,
   with no mover near, although it could drive on (the DWA's score has a local minimum there,
   typically at a corner of a raw path) drives on instead, along the admissible forward rollout
   that ends closest to its path, for the same distance, then replans (``forward_recovery``).
   Before the stuck breaker, when a mover that yields to the car stands head-on with the car in its
   way (each waits for the other), the replan keeps off that mover's whole patrol line, so the car
   makes room and the mover passes (``yield_room``).

Every replan around marked cells (blockers, sweeps, a closed stretch) is post-processed on the grid
with those cells blocked, so the smoothing's shortcuts cannot cut back through them.

The planner knows nothing of Gymnasium: :mod:`planners.simulation` runs it on a grid with moving
discs, and :class:`agents.expert.ExpertPolicy` wraps it for the env.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, fields

import numpy as np
from numba import njit

from planners.api import METHODS, plan
from planners.dwa import ClassicDWA, DWAResult, ImprovedDWA, _DWABase
from planners.grid import GridMap
from planners.obstacles import MovingObstacles
from planners.prediction import disc_layout, mover_discs, yielding_in_way
from planners.smoothing import relax_path, resample_polyline
from planners.vehicle import VehicleParams


@dataclass(frozen=True)
class FusionConfig:
    """Global planning and tracking parameters of :class:`BJADWAPlanner`.

    ``global_method``: a ``planners.METHODS`` name; ``smoothing``: post-process the global path;
    ``plan_inflation``: grid inflation (m) for global planning, ``None`` = half the car's width;
    ``lookahead`` (m): the DWA's local goal lies this far beyond the reach of its rollouts
    (``horizon × max_speed``) along the path; ``replan_deviation`` (m); ``blocked_timeout`` (s);
    ``blocker_range`` (m): movers this close to the car are marked when replanning around a blocker;
    ``goal_tolerance`` (m): the car stops within this distance of the goal; ``relax_clearance`` (m):
    the reference path is relaxed away from obstacles closer than this (the elastic band,
    ``planners.smoothing.relax_path``; 0 = off).

    Gap acceptance (``conflict_check``): the path ahead (``conflict_distance`` m) is checked against
    the movers' constant-velocity predictions (``conflict_horizon`` s): a path point is in conflict
    when a mover comes within its radius + half the car's width + ``conflict_lateral`` m while the
    car (driving at full speed to enter, at 70 % of it to leave, ± ``conflict_time_buffer`` s) would
    be there. The car then gets a stop line ``stop_buffer`` m before the first conflict — unless it
    can no longer stop before it (it is committed and the DWA's own checks carry it through).
    While a stop line stands, the path is replanned at most every ``conflict_replan_interval`` s
    with the movers' predicted sweeps (``sweep_horizon`` s) marked as obstacles; a path around
    them replaces the reference, otherwise the car waits.

    ``avoid_narrow``: plan first on the inflated grid with its one-cell passages closed
    (:func:`narrow_cells`) and take that path if it is at most 1.5x (+2 cells) as long as the
    shortest; a car with a turning radius near the cell size cannot enter them round a corner.

    Recovery (only for a car with ``min_speed < 0``): after standing ``recovery_timeout`` s with no
    stop line, back up ``recovery_distance`` m (see the module docstring); 0 turns it off. The car
    counts as standing below ``stall_speed`` m/s (a car dithering back and forth at a few cm/s is
    stalled too). Stuck breaker: when a recovery starts for the ``stuck_recoveries``-th time in a row
    within ``stuck_radius`` m of where the previous one started (the way ahead stays blocked — typically by a
    mover patrolling the corridor ahead, or a corner the car cannot round), the replan after backing
    up closes the next ``stuck_block`` m of the path, so the car takes another way round if there is
    one at most twice (+5 m) as long; 0 turns it off. ``yield_room``: the replan after backing up
    first keeps off the patrol line (``MovingObstacles.patrol_ends``) of every mover that yields to
    the car (``MovingObstacles.yields``), is within ``blocker_range`` and has the car in its way,
    if such a path is at most twice (+5 m) as long (:meth:`BJADWAPlanner._around_patrol`).

    ``jump_links``: let a BJA* global method use its jump links (straight steps of any length along
    the open stretches of S→G, see :mod:`planners.search.bja_star`). Off for the car: such a step
    may pass closer to a corner of the inflated grid than any 24-neighbourhood move, and on the
    Oncoming road it keeps the reference on the S→G line.

    ``forward_recovery``: a car without a reverse gear (``min_speed >= 0``) that has stood for
    ``recovery_timeout`` s with no stop line and no mover within ``blocker_range``, although some
    forward command is admissible (a local minimum of the DWA's score, typically at a corner of the
    path), drives on for
    ``recovery_distance`` m along the admissible forward rollout that ends closest to the path,
    lined up with it (:func:`_forward_escape`), then replans from there.

    ``straighten``: let a BJA* global method reduce its path to key nodes by line of sight on the
    planning grid (see :mod:`planners.search.straighten`). Off for the car: the post-processing
    removes the redundant nodes itself, with the car's clearance checked, which a plain line of
    sight does not do. ``bja_weight``: the adaptive weight w of a BJA* global method's fast mode for
    the car; 1.1, the value the expert was validated with (BJA*'s own default is greedier, for
    speed on large maps).
    """

    global_method: str = "bja_star"
    smoothing: bool = True
    plan_inflation: float | None = None
    lookahead: float = 1.0
    replan_deviation: float = 1.0
    blocked_timeout: float = 4.0
    blocker_range: float = 3.0
    goal_tolerance: float = 0.5
    conflict_check: bool = True
    conflict_horizon: float = 8.0
    conflict_distance: float = 10.0
    conflict_lateral: float = 0.15
    conflict_time_buffer: float = 1.0
    stop_buffer: float = 0.3
    conflict_replan_interval: float = 1.0
    relax_clearance: float = 1.0
    sweep_horizon: float = 8.0
    recovery_timeout: float = 3.0
    avoid_narrow: bool = True
    recovery_distance: float = 0.6
    stuck_recoveries: int = 2
    stall_speed: float = 0.05
    stuck_block: float = 5.0
    stuck_radius: float = 1.5
    yield_room: bool = True
    jump_links: bool = False
    forward_recovery: bool = True
    straighten: bool = False
    bja_weight: float = 1.1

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


@njit(cache=True)
def _conflict_zone(pts: np.ndarray, pos: np.ndarray, vel: np.ndarray, reach: np.ndarray, horizon: float,
                   e_in: np.ndarray, e_out: np.ndarray) -> int:
    """Gap acceptance on sampled path points ``pts (J, 2)``: mover disc ``m`` occupies point ``j``
    while ``|pos_m + vel_m·t − pts_j| <= reach_m`` (``t`` in ``[t_in, t_out]``); a clash is an
    occupancy within ``horizon`` s overlapping the car's stay ``[e_in_j, e_out_j]``. Returns the first
    point of the swept stretch (points the clashing movers will ever pass) that contains the first
    clash, or -1 when nothing clashes."""
    nj = pts.shape[0]
    nm = pos.shape[0]
    t_in = np.empty((nj, nm))
    t_out = np.empty((nj, nm))
    for j in range(nj):
        for m in range(nm):
            dx = pos[m, 0] - pts[j, 0]
            dy = pos[m, 1] - pts[j, 1]
            a = vel[m, 0] * vel[m, 0] + vel[m, 1] * vel[m, 1]
            b = 2.0 * (dx * vel[m, 0] + dy * vel[m, 1])
            c = dx * dx + dy * dy - reach[m] * reach[m]
            if a < 1e-9:
                t_in[j, m], t_out[j, m] = (0.0, np.inf) if c <= 0.0 else (np.inf, -np.inf)
                continue
            disc = b * b - 4.0 * a * c
            if disc < 0.0:
                t_in[j, m], t_out[j, m] = np.inf, -np.inf
                continue
            root = np.sqrt(disc)
            t_in[j, m] = max((-b - root) / (2.0 * a), 0.0)
            t_out[j, m] = (-b + root) / (2.0 * a)
    for j in range(nj):
        for m in range(nm):
            if (t_out[j, m] >= 0.0 and t_in[j, m] <= horizon and t_in[j, m] <= e_out[j]
                    and t_out[j, m] >= e_in[j]):
                # walk back while any mover clashing here will ever pass the point before
                start = j
                while start > 0:
                    swept = False
                    for q in range(nm):
                        cq = (t_out[j, q] >= 0.0 and t_in[j, q] <= horizon and t_in[j, q] <= e_out[j]
                              and t_out[j, q] >= e_in[j])
                        if cq and t_out[start - 1, q] >= 0.0:
                            swept = True
                            break
                    if not swept:
                        break
                    start -= 1
                return start
    return -1


def narrow_cells(blocked: np.ndarray) -> np.ndarray:
    """Free cells of one-cell passages: blocked (or the map edge) on both sides, left and right or
    above and below."""
    pad = np.pad(np.asarray(blocked, dtype=bool), 1, constant_values=True)
    lr = pad[1:-1, :-2] & pad[1:-1, 2:]
    ud = pad[:-2, 1:-1] & pad[2:, 1:-1]
    return ~blocked & (lr | ud)


def _with_free(grid: GridMap, source: np.ndarray, cells: tuple[tuple[int, int], ...]) -> GridMap:
    """``grid`` with the in-bounds ``(x, y)`` cells freed where ``source`` has them free."""
    mask = grid.blocked.copy()
    for x, y in cells:
        if 0 <= x < grid.width and 0 <= y < grid.height and not source[y, x]:
            mask[y, x] = False
    return GridMap(mask, grid.resolution, grid.name)


def _line_up_cost(ends: np.ndarray, path: np.ndarray) -> np.ndarray:
    """How far rollout end poses ``ends (n, 3)`` are from lying on ``path`` lined up with it: the
    distance to its nearest point plus the heading error against its tangent there (m + 0.3 m/rad)."""
    d = np.hypot(ends[:, None, 0] - path[None, :, 0], ends[:, None, 1] - path[None, :, 1])
    j = np.minimum(np.argmin(d, axis=1), len(path) - 2)
    tangent = np.arctan2(path[j + 1, 1] - path[j, 1], path[j + 1, 0] - path[j, 0])
    err = np.abs((tangent - ends[:, 2] + np.pi) % (2 * np.pi) - np.pi)
    return d[np.arange(len(ends)), j] + 0.3 * err


def _forward_escape(result: DWAResult, path: np.ndarray | None = None) -> int | None:
    """Recovery of a car without a reverse gear, stalled although it could drive on (a local minimum
    of the DWA's score at a corner): the admissible forward command of at least half the fastest
    admissible speed whose rollout ends closest to ``path``, lined up with it
    (:func:`_line_up_cost`; the fastest when ``path`` is ``None``), or ``None`` when no forward
    command is admissible (the car is boxed in, or waits for a mover: it stays)."""
    ahead = np.flatnonzero(result.admissible & (result.commands[:, 0] > 1e-6))
    if len(ahead) == 0:
        return None
    fastest = float(np.max(result.commands[ahead, 0]))
    ahead = ahead[result.commands[ahead, 0] >= 0.5 * fastest]
    if path is None or len(path) < 2:
        return int(ahead[np.argmax(result.commands[ahead, 0])])
    cost = _line_up_cost(result.trajectories[ahead, -1, :3], path) - 1e-3 * result.commands[ahead, 0]
    return int(ahead[int(np.argmin(cost))])


class BJADWAPlanner:
    """BJA* + post-processing + improved DWA (paper §2.3), or any global method + any DWA.

    >>> planner = BJADWAPlanner(grid, VehicleParams(), dt=0.1)
    >>> planner.reset(state, goal)                 # plans the reference path
    >>> step = planner.step(state, movers)         # step.command = (v, δ)

    ``classic()`` builds the "A* + DWA" baseline: A* (raw path, no post-processing) + classic DWA
    (:data:`CLASSIC_FUSION`).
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
        inflation = self.config.plan_inflation
        self._inflation = 0.5 * self.vehicle.width if inflation is None else float(inflation)
        self._plan_grid = GridMap(grid.inflated(self._inflation), grid.resolution, grid.name + "+infl")
        self._wide_grid: GridMap | None = None
        if self.config.avoid_narrow:
            narrow = narrow_cells(self._plan_grid.blocked)
            if narrow.any():
                self._wide_grid = GridMap(self._plan_grid.blocked | narrow, grid.resolution,
                                          grid.name + "+wide")
        self.reference_path = np.empty((0, 2))
        self.goal = np.zeros(2)
        self._s = np.empty(0)
        self.progress = 0.0
        self.blocked_time = 0.0
        self.replans = 0
        self.global_plan_ms = 0.0
        #: arc length of the current stop line (gap acceptance), or None
        self.stop_line: float | None = None
        self._since_conflict_plan = np.inf
        self.last_sharp_turn = 0.0
        self.stall_time = 0.0
        #: metres still to back up in a recovery manoeuvre (0 = driving normally)
        self.reversing = 0.0
        self.recoveries = 0
        #: recovery replans that kept off a yielding mover's patrol line / closed the stretch ahead
        self.yield_rooms = 0
        self.stuck_breaks = 0
        self._stuck_xy: np.ndarray | None = None
        self._stuck_count = 0

    @classmethod
    def classic(cls, grid: GridMap, vehicle: VehicleParams | None = None, dt: float = 0.1,
                **config: object) -> BJADWAPlanner:
        """The "A* + DWA" baseline: raw A* path (no post-processing, elastic band or gap
        acceptance), classic (Fox et al.) DWA; ``config`` overrides :data:`CLASSIC_FUSION`."""
        vehicle = vehicle or VehicleParams()
        cfg = FusionConfig(**{**CLASSIC_FUSION, **config})  # type: ignore[arg-type]
        return cls(grid, vehicle, ClassicDWA(vehicle), cfg, dt)

    # ------------------------------------------------------------------ global planning
    def plan_reference(self, start_xy: np.ndarray, goal_xy: np.ndarray,
                       extra_blocked: np.ndarray | None = None) -> np.ndarray | None:
        """The reference path (world metres) from ``start_xy`` to ``goal_xy``; ``None`` if no path.

        ``extra_blocked`` (bool mask like ``grid.blocked``) marks additional obstacles (blockers).
        """
        t0 = time.perf_counter()
        start = tuple(int(c) for c in self.grid.world_to_cell(start_xy))
        goal = tuple(int(c) for c in self.grid.world_to_cell(goal_xy))
        method = self.config.global_method
        path = None
        relax_grid = self.grid
        if extra_blocked is not None:         # the marked cells, but the car's and the goal's stay open
            relax_grid = _with_free(self.grid.with_blocked(extra_blocked), self.grid.blocked, (start, goal))
        bases = [self._plan_grid, self.grid]
        if self._wide_grid is not None:
            bases.insert(0, self._wide_grid)
        for base in bases:
            g = base if extra_blocked is None else base.with_blocked(extra_blocked)
            if base is self._wide_grid:       # the car's own cell and the goal's stay open
                g = _with_free(g, self._plan_grid.blocked, (start, goal))
            if not (g.is_free(start) and g.is_free(goal)):
                continue
            opts = ({"jump_links": self.config.jump_links, "straighten": self.config.straighten,
                     "weight": self.config.bja_weight} if method in ("bja_star", "bja_star_1") else {})
            result = plan(g, start, goal, method=method, **opts)
            if not result.success:
                continue
            if base is self._wide_grid:
                # the way round the one-cell passages only if it is at most 1.5x (+2 cells) as long
                ref = self._plan_grid
                if extra_blocked is not None:
                    ref = ref.with_blocked(extra_blocked)
                if ref.is_free(start) and ref.is_free(goal):
                    if result.length > 1.5 * plan(ref, start, goal, method="astar").length + 2.0:
                        continue
            # post-processed on the grid with the extra obstacles too: its shortcuts must not cut
            # back through the blockers the path was planned around
            path, self.last_sharp_turn = self._post_process(relax_grid, result.path)
            break
        self.global_plan_ms += (time.perf_counter() - t0) * 1e3
        if path is None:
            return None
        path = np.concatenate([np.asarray(start_xy, float)[None], path[1:-1],
                               np.asarray(goal_xy, float)[None]]) if len(path) >= 2 else path
        path = resample_polyline(path, min(0.25, 0.5 * self.grid.resolution))
        if self.config.relax_clearance > 0:
            # relaxed away from the obstacles and, when given, the marked movers' sweeps
            relaxed = relax_path(relax_grid, path, self.config.relax_clearance)
            path = resample_polyline(relaxed, min(0.25, 0.5 * self.grid.resolution))
        return path

    def _post_process(self, grid: GridMap, cells: np.ndarray) -> tuple[np.ndarray, float]:
        """Cell path → world polyline (post-processing of paper §2.3 when ``smoothing``, its line of
        sight and corner clearance checked on ``grid``) and the largest deflection (rad) of a corner
        the smoothing had to leave sharp (0 if none)."""
        if self.config.smoothing:
            try:
                from planners.smoothing import smooth_path
            except ModuleNotFoundError:
                smooth_path = None
            if smooth_path is not None:
                res = smooth_path(grid, cells, clearance=self._inflation,
                                  max_curvature=self.vehicle.max_curvature)
                sharp = [abs(c.deflection) for c in res.sharp_corners]
                return np.asarray(res.path, dtype=np.float64), max(sharp, default=0.0)
        return grid.cell_to_world(cells), 0.0

    def set_reference(self, path: np.ndarray) -> None:
        """Track ``path`` ((N, 2) metres) from now on."""
        path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
        if len(path) == 0 or not np.all(np.isfinite(path)):
            raise ValueError("reference path must be a non-empty finite (N, 2) array")
        if len(path) == 1:
            path = np.concatenate([path, path])
        self.reference_path = path
        seg = np.hypot(*np.diff(path, axis=0).T)
        self._s = np.concatenate([[0.0], np.cumsum(seg)])
        self.progress = 0.0

    def reset(self, state: np.ndarray, goal: np.ndarray, reference_path: np.ndarray | None = None,
              movers: MovingObstacles | None = None) -> None:
        """Start an episode: plan the reference path from ``state`` to ``goal`` (or use the one given);
        with ``movers`` (and ``conflict_check``) a path keeping out of their predicted sweeps is
        preferred when an acceptable one exists."""
        state = np.asarray(state, dtype=np.float64).reshape(5)
        self.goal = np.asarray(goal, dtype=np.float64).reshape(2)
        self.blocked_time = 0.0
        self.replans = 0
        self.global_plan_ms = 0.0
        self.stop_line = None
        self._since_conflict_plan = np.inf
        self.stall_time = 0.0
        self.reversing = 0.0
        self.recoveries = 0
        self.yield_rooms = 0
        self.stuck_breaks = 0
        self._stuck_xy: np.ndarray | None = None
        self._stuck_count = 0
        if reference_path is None:
            reference_path = self.plan_reference(state[:2], self.goal)
            if reference_path is None:   # nothing connects: head straight for the goal
                reference_path = np.stack([state[:2], self.goal])
        self.set_reference(reference_path)
        if movers is not None and self.config.conflict_check and len(movers):
            # prefer, from the start, a path that keeps out of the movers' predicted sweeps
            mask = self._sweep_mask(state, movers)
            new = None if mask is None else self.plan_reference(state[:2], self.goal, extra_blocked=mask)
            if new is not None and self._acceptable_detour(state, new):
                self.set_reference(new)

    # ------------------------------------------------------------------ tracking
    def _project(self, xy: np.ndarray) -> tuple[float, float]:
        """Progress (arc length) and distance of the car's projection, searched forward from the
        current progress (window −0.5 m … +lookahead + 2 m) so that loops are not short-cut."""
        path, s = self.reference_path, self._s
        lo = np.searchsorted(s, self.progress - 0.5, side="right") - 1
        hi = np.searchsorted(s, self.progress + 2.0 * self.config.replan_deviation + 2.0, side="right")
        lo = max(lo, 0)
        hi = min(max(hi, lo + 2), len(path))
        a = path[lo:hi - 1]
        b = path[lo + 1:hi]
        d = b - a
        l2 = np.maximum((d * d).sum(axis=1), 1e-12)
        u = np.clip(((xy - a) * d).sum(axis=1) / l2, 0.0, 1.0)
        q = a + u[:, None] * d
        dist = np.hypot(*(q - xy).T)
        k = int(np.argmin(dist))
        prog = s[lo + k] + u[k] * (s[lo + k + 1] - s[lo + k])
        return max(float(prog), self.progress), float(dist[k])

    def point_at(self, s_query: float) -> np.ndarray:
        """The reference path's point at arc length ``s_query`` (clipped to the path)."""
        s = self._s
        s_query = min(max(s_query, 0.0), float(s[-1]))
        return np.array([np.interp(s_query, s, self.reference_path[:, 0]),
                         np.interp(s_query, s, self.reference_path[:, 1])])

    def _local_path(self, s_from: float, s_to: float) -> tuple[np.ndarray, float]:
        """The stretch of path covering ``[s_from, s_to]`` (at most 60 points) and the arc length of
        its first point."""
        s = self._s
        lo = max(int(np.searchsorted(s, s_from, side="right")) - 1, 0)
        hi = min(int(np.searchsorted(s, s_to, side="left")) + 1, len(s))
        pts = self.reference_path[lo:max(hi, lo + 2)]
        if len(pts) > 60:
            pts = pts[np.linspace(0, len(pts) - 1, 60).astype(np.int64)]
        return pts, float(s[lo])

    def _time_to(self, ds: np.ndarray, v0: float, v_cruise: float) -> np.ndarray:
        """Time for the car to cover ``ds`` m from speed ``v0``, accelerating at its limit to
        ``v_cruise`` (0 for ``ds <= 0``)."""
        a = self.vehicle.max_accel
        v0 = min(max(v0, 0.0), v_cruise)
        d_acc = (v_cruise ** 2 - v0 ** 2) / (2 * a)
        ds = np.maximum(ds, 0.0)
        t_acc = (-v0 + np.sqrt(v0 ** 2 + 2 * a * np.minimum(ds, d_acc))) / a
        return t_acc + np.maximum(ds - d_acc, 0.0) / v_cruise

    def _conflict_stop(self, state: np.ndarray, movers: MovingObstacles | None) -> float | None:
        """Arc length of the stop line before the first path point a mover will occupy when the
        car would be there (see :class:`FusionConfig`), or ``None``."""
        cfg = self.config
        pos, vel, rad = mover_discs(movers)
        if len(pos) and movers.yields.any():
            # a mover that yields stops for the car in its way: no gap to wait for
            keep = ~movers.yields[disc_layout(movers)[0]]
            pos, vel, rad = pos[keep], vel[keep], rad[keep]
        if len(pos) == 0:
            return None
        s0 = self.progress
        s_end = min(s0 + cfg.conflict_distance, float(self._s[-1]))
        if s_end <= s0:
            return None
        s_q = np.arange(s0, s_end, 0.25)
        pts = np.stack([np.interp(s_q, self._s, self.reference_path[:, 0]),
                        np.interp(s_q, self._s, self.reference_path[:, 1])], axis=1)
        half_len, half_w = 0.5 * self.vehicle.length, 0.5 * self.vehicle.width
        # when the car would be at each point (its front entering, its rear leaving)
        v0 = float(state[3])
        vmax = self.vehicle.max_speed
        ds = s_q - s0
        e_in = self._time_to(ds - half_len - cfg.stop_buffer, v0, vmax) - cfg.conflict_time_buffer
        e_out = self._time_to(ds + half_len + cfg.stop_buffer, v0, 0.7 * vmax) + cfg.conflict_time_buffer
        j = _conflict_zone(pts, pos, vel, rad + half_w + cfg.conflict_lateral, cfg.conflict_horizon,
                           e_in, e_out)
        if j < 0:
            return None
        s_stop = float(s_q[j]) - half_len - cfg.stop_buffer
        braking = v0 * v0 / (2.0 * self.vehicle.max_accel)
        if s_stop - s0 < braking + 0.05:
            return None          # committed: cannot stop before the conflict any more
        return s_stop

    def _blockers_mask(self, state: np.ndarray, movers: MovingObstacles | None) -> np.ndarray | None:
        """Cells covered by the movers near the car (inflated by half the car's width)."""
        pos, _, rad = mover_discs(movers)
        if len(pos) == 0:
            return None
        near = np.hypot(*(pos - state[:2]).T) - rad <= self.config.blocker_range
        if not near.any():
            return None
        res = self.grid.resolution
        ys, xs = np.mgrid[0:self.grid.height, 0:self.grid.width]
        centres = np.stack([(xs + 0.5) * res, (ys + 0.5) * res], axis=-1)
        mask = np.zeros(self.grid.shape, dtype=bool)
        for p, r in zip(pos[near], rad[near], strict=True):
            mask |= np.hypot(*(centres - p).transpose(2, 0, 1)) <= r + self._inflation + 0.5 * res
        car = self.grid.world_to_cell(state[:2])
        if self.grid.in_bounds(car):
            mask[car[1], car[0]] = False
        return mask

    def _acceptable_detour(self, state: np.ndarray, path: np.ndarray) -> bool:
        """A detour around movers is taken only if the car can drive into it as it is heading
        (the path 1 m ahead within 60° of its heading), the post-processing left no corner of more
        than 60° that the car cannot round (a right-angle turn in a one-cell passage leads into a
        pocket it cannot leave without reversing), and it is at most 1.5× (+2 m) as long as what is
        left of the current path."""
        if self.last_sharp_turn > np.pi / 3:
            return False
        seg = np.hypot(*np.diff(path, axis=0).T)
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        remaining = float(self._s[-1]) - self.progress
        if cum[-1] > 1.5 * remaining + 2.0:
            return False
        ahead = np.array([np.interp(min(1.0, cum[-1]), cum, path[:, 0]),
                          np.interp(min(1.0, cum[-1]), cum, path[:, 1])]) - state[:2]
        if np.hypot(*ahead) < 1e-6:
            return True
        turn = np.arctan2(ahead[1], ahead[0]) - state[2]
        return abs((turn + np.pi) % (2 * np.pi) - np.pi) <= np.pi / 3

    def _capsule_mask(self, state: np.ndarray, a: np.ndarray, b: np.ndarray,
                      reach: np.ndarray) -> np.ndarray | None:
        """Cells whose centre lies within ``reach[i]`` of segment ``a[i]``–``b[i]``, the car's own
        cell excepted; ``None`` when there are none."""
        res = self.grid.resolution
        mask = np.zeros(self.grid.shape, dtype=bool)
        for p, q, r in zip(a, b, reach, strict=True):
            lo = np.floor((np.minimum(p, q) - r) / res).astype(int)
            hi = np.floor((np.maximum(p, q) + r) / res).astype(int)
            lo = np.maximum(lo, 0)
            hi = np.minimum(hi, [self.grid.width - 1, self.grid.height - 1])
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
        car = self.grid.world_to_cell(state[:2])
        if self.grid.in_bounds(car):
            mask[car[1], car[0]] = False
        return mask if mask.any() else None

    def _sweep_mask(self, state: np.ndarray, movers: MovingObstacles | None) -> np.ndarray | None:
        """Cells within reach of the movers' constant-velocity sweeps over ``sweep_horizon`` s
        (disc radius + half the car's width + ``conflict_lateral``), the car's own cell excepted."""
        pos, vel, rad = mover_discs(movers)
        if len(pos) == 0:
            return None
        reach = rad + 0.5 * self.vehicle.width + self.config.conflict_lateral
        return self._capsule_mask(state, pos, pos + vel * self.config.sweep_horizon, reach)

    def _detour_within(self, state: np.ndarray, mask: np.ndarray | None) -> np.ndarray | None:
        """A path with the ``mask`` cells blocked, if one exists at most twice (+5 m) as long as what
        is left of the current one; else ``None``."""
        new = None if mask is None else self.plan_reference(state[:2], self.goal, extra_blocked=mask)
        if new is None:
            return None
        length = float(np.hypot(*np.diff(new, axis=0).T).sum())
        if length > 2.0 * (float(self._s[-1]) - self.progress) + 5.0:
            return None
        return new

    def _around_stuck(self, state: np.ndarray) -> np.ndarray | None:
        """A path that avoids the next ``stuck_block`` m of the reference path (cells within half a
        cell of it, the car's own cell excepted), if one exists at most twice (+5 m) as long as what
        is left of the current one; else ``None``."""
        s_from = self.progress + 0.5
        s_q = np.arange(s_from, min(s_from + self.config.stuck_block, float(self._s[-1])), 0.25)
        if len(s_q) < 2:
            return None
        pts = np.stack([np.interp(s_q, self._s, self.reference_path[:, 0]),
                        np.interp(s_q, self._s, self.reference_path[:, 1])], axis=1)
        mask = self._capsule_mask(state, pts[:-1], pts[1:], np.full(len(pts) - 1, 0.5 * self.grid.resolution))
        return self._detour_within(state, mask)

    def _around_patrol(self, state: np.ndarray, movers: MovingObstacles | None) -> np.ndarray | None:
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
        mask = self._capsule_mask(state, ends[:, 0:2], ends[:, 2:4], reach)
        if mask is not None:               # the goal stays open (a patrol line may pass it)
            goal = self.grid.world_to_cell(self.goal)
            mask[goal[1], goal[0]] = False
        return self._detour_within(state, mask)

    def step(self, state: np.ndarray, movers: MovingObstacles | None = None) -> FusionStep:
        """One control step: the command ``(v, δ)`` for the car in ``state`` among ``movers``."""
        t0 = time.perf_counter()
        cfg = self.config
        state = np.asarray(state, dtype=np.float64).reshape(5)
        if len(self.reference_path) == 0:
            raise ValueError("BJADWAPlanner.step called before reset(state, goal)")
        replanned = ""
        if np.hypot(*(state[:2] - self.goal)) <= cfg.goal_tolerance:
            return FusionStep((0.0, float(state[4])), None, self.goal.copy(), self.progress, 0.0,
                              done=True, plan_ms=(time.perf_counter() - t0) * 1e3)
        self.progress, deviation = self._project(state[:2])
        if deviation > cfg.replan_deviation:
            new = self.plan_reference(state[:2], self.goal)
            if new is not None:
                self.set_reference(new)
                self.replans += 1
                replanned = "deviation"
                self.progress, deviation = self._project(state[:2])
        if self.blocked_time >= cfg.blocked_timeout:
            self.blocked_time = 0.0
            mask = self._blockers_mask(state, movers)
            if mask is not None:
                new = self.plan_reference(state[:2], self.goal, extra_blocked=mask)
                if new is not None and self._acceptable_detour(state, new):
                    self.set_reference(new)
                    self.replans += 1
                    replanned = "blocked"
                    self.progress, deviation = self._project(state[:2])
        ahead = self.dwa.config.horizon * self.vehicle.max_speed + cfg.lookahead   # beyond every rollout
        target = self.point_at(self.progress + ahead)
        stop = self._conflict_stop(state, movers) if cfg.conflict_check else None
        self._since_conflict_plan += self.dt
        if stop is not None and self._since_conflict_plan >= cfg.conflict_replan_interval:
            # the path ahead is contested: look for a way around the movers' predicted sweeps
            self._since_conflict_plan = 0.0
            mask = self._sweep_mask(state, movers)
            new = None if mask is None else self.plan_reference(state[:2], self.goal, extra_blocked=mask)
            if new is not None and self._acceptable_detour(state, new):
                self.set_reference(new)
                self.replans += 1
                replanned = "conflict"
                self.progress, deviation = self._project(state[:2])
                stop = self._conflict_stop(state, movers)
                target = self.point_at(self.progress + ahead)
        local, s_local = self._local_path(self.progress - 0.5, self.progress + ahead + 1.0)
        result = self.dwa.control(state, self.grid, target, local, movers, self.goal, cfg.goal_tolerance,
                                  None if stop is None else stop - s_local)
        self.stop_line = stop
        stopped = abs(state[3]) < 0.05 and result.command[0] < 0.05
        waiting = stop is not None and not result.braking and not self._movers_standing(state, movers)
        held = (result.braking or stopped) and not waiting
        self.blocked_time = self.blocked_time + self.dt if held else 0.0
        command = result.command
        # stalled: (nearly) standing — a car dithering at a few cm/s back and forth counts too
        creeping = abs(state[3]) < cfg.stall_speed and result.command[0] < cfg.stall_speed
        self.stall_time = self.stall_time + self.dt if creeping and stop is None else 0.0
        # without a reverse gear: drive on only out of a static stall — a car held by movers
        # (within ``blocker_range``) waits for them or replans round them (``blocked_timeout``)
        can_recover = self.vehicle.min_speed < 0 or (
            cfg.forward_recovery and not self._movers_near(state, movers)
            and _forward_escape(result) is not None)
        if self.reversing <= 0.0 and (cfg.recovery_distance > 0 and self.stall_time >= cfg.recovery_timeout
                                      and can_recover):
            self.reversing = cfg.recovery_distance
            self.recoveries += 1
            self.stall_time = 0.0
            # stuck again where the last recovery started: count it (the way ahead stays blocked)
            same = (self._stuck_xy is not None
                    and float(np.hypot(*(state[:2] - self._stuck_xy))) <= cfg.stuck_radius)
            self._stuck_count = self._stuck_count + 1 if same else 1
            if not same:
                self._stuck_xy = state[:2].copy()
        if self.reversing > 0.0:
            back = (self._reverse_command(state, result, target) if self.vehicle.min_speed < 0
                    else self._forward_command(result))
            if back is None:
                self.reversing = 0.0
            else:
                command = back
                self.reversing -= abs(float(state[3])) * self.dt + 1e-3
                if self.reversing <= 0.0:       # backed up: plan afresh from here
                    self.reversing = 0.0
                    # a yielding mover waits head-on for the car: keep off its patrol line
                    new = self._around_patrol(state, movers) if cfg.yield_room else None
                    self.yield_rooms += new is not None
                    if new is None and 0 < cfg.stuck_recoveries <= self._stuck_count:
                        # stuck at the same place again and again: try another way round, with the
                        # stretch of the path ahead (``stuck_block`` m) closed
                        new = self._around_stuck(state)
                        self._stuck_count = 0 if new is not None else self._stuck_count
                        self.stuck_breaks += new is not None
                    if new is None:
                        new = self.plan_reference(state[:2], self.goal)
                    if new is not None:
                        self.set_reference(new)
                        self.replans += 1
                        replanned = "recovery"
        return FusionStep(command, result, target, self.progress, deviation, replanned,
                          plan_ms=(time.perf_counter() - t0) * 1e3)

    def _movers_near(self, state: np.ndarray, movers: MovingObstacles | None) -> bool:
        """Some mover is within ``blocker_range`` of the car."""
        pos, _, rad = mover_discs(movers)
        near = np.hypot(*(pos - state[:2]).T) - rad <= self.config.blocker_range
        return bool(len(pos)) and bool(np.any(near))

    def _movers_standing(self, state: np.ndarray, movers: MovingObstacles | None) -> bool:
        """Every mover within ``blocker_range`` of the car stands still (and there is one)."""
        pos, vel, rad = mover_discs(movers)
        if len(pos) == 0:
            return False
        near = np.hypot(*(pos - state[:2]).T) - rad <= self.config.blocker_range
        return bool(near.any()) and bool(np.all(np.hypot(*vel[near].T) < 0.05))

    def _forward_command(self, result: DWAResult) -> tuple[float, float] | None:
        """The recovery command of a car without a reverse gear (:func:`_forward_escape`), or ``None``."""
        k = _forward_escape(result, self.reference_path)
        return None if k is None else (float(result.commands[k, 0]), float(result.commands[k, 1]))

    def _reverse_command(self, state: np.ndarray, result: DWAResult,
                         target: np.ndarray) -> tuple[float, float] | None:
        """The admissible reverse command of the dynamic window whose rollout ends heading most
        towards ``target``; when none is admissible, the reverse command whose rollout keeps the
        largest gap if that gap is positive or no smaller than the standing car's; else ``None``."""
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
        cost = (_line_up_cost(result.trajectories[back, -1, :3], self.reference_path)
                - 1e-3 * np.abs(result.commands[back, 0]))
        k = back[int(np.argmin(cost))]
        return float(result.commands[k, 0]), float(result.commands[k, 1])
