"""Dynamic Window Approach: the paper's improved DWA (§2.2.2–2.2.4, Eq. 9–13) and the classic
DWA of Fox, Burgard & Thrun (1997), the "A* + DWA" baseline.

One control step:

1. **Dynamic window.** From the current speed ``v₀`` and steering angle ``δ₀``, the commands the
   bicycle model can reach within ``window_time`` seconds at its acceleration and steering-rate
   limits, clipped to the speed and steering-angle limits:
   ``v ∈ [v₀ − a_max·T_w, v₀ + a_max·T_w] ∩ [v_min, v_max]``,
   ``δ ∈ [δ₀ − δ̇_max·T_w, δ₀ + δ̇_max·T_w] ∩ [−δ_max, δ_max]``, sampled ``n_speed × n_steer``.
2. **Rollouts.** Each constant command is rolled out for ``horizon`` seconds at ``dt`` with
   :func:`planners.vehicle.step_state` (the function the env steps the ego with), followed by a
   braking tail (command ``v = 0``, same steering) until the car stands still. All samples are
   rolled out, checked and scored in one compiled pass (:func:`_evaluate`), which reads its inputs
   as named tuples: :class:`Rollouts`, :class:`StaticScene`,
   :class:`planners.prediction.MoverForecast`, :class:`Admissibility`, :class:`Scoring`.
3. **Admissibility.** The car is covered by ``n_ego_discs`` discs along its length. A rollout is
   inadmissible if any disc, at any instant of the rollout *or of its braking tail*, comes within
   ``safety_margin`` of a static obstacle (cells of the grid, outside the map counts as blocked;
   exact disc-to-square distance near obstacles, the grid's distance transform farther away) or of
   a moving obstacle **predicted at the same future instant** with constant velocity
   (``p(t) = p₀ + v·t``, reflected at the ends of a mover's known patrol line; each mover is
   covered by discs along its footprint: :mod:`planners.prediction`), for which the margin is
   ``safety_margin + mover_margin + mover_margin_growth·t`` (the prediction grows uncertain).
   "Cannot stop before the nearest obstacle" is exactly a collision in the braking tail; a stop
   line from the fusion's gap acceptance (``stop_at``) is respected the same way (the tail must
   end before it). The improved DWA also asks
   that the car can *rest* where the tail ends for ``rest_horizon`` s without a predicted mover
   running into it (a stopped car in a mover's way is hit, even if not at fault).
4. **Scoring** (improved DWA, every term in [0, 1]; each term is a compiled function below:
   :func:`speed_term`, :func:`path_heading_term`, :func:`goal_direction_term`,
   :func:`safety_term`, filled in by :func:`_score` and combined in :func:`_choose`):

   * ``V = tanh(v_c / v_max) / tanh(1)`` — speed, Eq. 9, ``v_c`` the rollout's mean speed,
     normalised so full speed scores 1;
   * ``θ = 1 − |θ_t − θ_p| / θ_max`` (clipped at 0) — path heading, Eq. 10, ``θ_t`` the heading at
     the end of the rollout and ``θ_p`` the reference path's tangent at the point of the path
     nearest the rollout's end;
   * ``A = 1 − |θ_t − θ_g| / π`` — goal direction, Eq. 11, ``θ_g`` the bearing from the rollout's
     end to its local goal: the point ``lookahead`` metres further along the reference path than
     the rollout end's projection (a pure-pursuit target per rollout, so a fast rollout is never
     punished for overtaking a look-ahead point fixed ahead of the car);
   * ``S = 1 − exp(−d_min² / 2σ_s²)`` — safety, Eq. 12 (read as its text says: low near
     obstacles), ``d_min`` the smallest gap between the car's discs and any obstacle, static or
     moving, along the rollout;
   * ``G = α·A + μ·S + λ·V + η·θ`` — Eq. 13. The paper's common factor σ cannot change the argmax,
     so its adaptive role is played by a **weight shift with local obstacle density** ρ ∈ [0, 1]
     (the fraction of the disc of radius ``density_radius`` around the car covered by blocked
     cells and movers): ``μ_eff = μ·(1 + κ·ρ)`` and ``λ_eff = λ·(1 − κ_v·ρ)``, with
     ``κ = density_gain`` and ``κ_v = min(density_gain, 1)`` — denser surroundings mean more
     weight on safety and less on speed (:meth:`ImprovedDWAConfig.effective_weights`).

   The classic DWA scores ``G = α·heading + β·dist + γ·velocity`` with each term divided by its
   maximum over the admissible samples (Fox et al.'s normalisation): heading = ``1 − |θ_t − θ_g|/π``
   (θ_g the bearing to the rollout's local goal, placed along the path as for Eq. 11),
   dist = the rollout's smallest gap capped at ``clearance_cap``, velocity = commanded speed
   (:func:`_score`). It
   knows no motion model: moving obstacles are seen as static at their current positions (what a
   range sensor shows), or not at all with ``movers_as_static=False``.
5. **Choice.** The admissible sample with the highest ``G`` (the first on ties). If none is
   admissible, the DWA brakes (the extra braking sample ``(0, δ₀)``): the stop-and-wait behaviour
   of the paper's oncoming-car scenario — unless a mover is predicted to run into the braking car
   sooner than into some other rollout, in which case it evades along the rollout whose first
   violation comes latest. Replanning around a blocker is the fusion's job
   (:mod:`planners.fusion`).
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import NamedTuple

import numpy as np
from numba import njit

from planners.geometry import (
    arc_lengths,
    bilinear,
    point_at,
    point_obstacle_distance,
    project_onto_polyline,
    wrap_angle,
)
from planners.grid import GridMap, register_cache
from planners.obstacles import MovingObstacles
from planners.prediction import MoverForecast, forecast
from planners.vehicle import VehicleParams, step_state

MODE_IMPROVED, MODE_CLASSIC = 0, 1
_TANH1 = math.tanh(1.0)
_HALF_DIAG = 0.5 * math.sqrt(2.0)
#: no distance transform: :func:`planners.geometry.point_obstacle_distance` scans the cells
_SCAN = np.empty((0, 0))


# ---------------------------------------------------------------------------------------- configs
def _require(cfg: object, keys: tuple[str, ...], ok: Callable[[float], bool], rule: str) -> None:
    """Raise a ValueError naming the first of ``keys`` whose value in ``cfg`` is not ``ok``."""
    for key in keys:
        val = getattr(cfg, key)
        if not ok(val):
            raise ValueError(f"{type(cfg).__name__}.{key} must be {rule}, got {val}")


def _check_config(cfg: object) -> None:
    """Validate every field of a DWA config dataclass, naming the offending key."""
    numbers = tuple(f.name for f in fields(cfg) if not isinstance(getattr(cfg, f.name), bool))  # type: ignore
    _require(cfg, numbers, np.isfinite, "finite")
    _require(cfg, ("horizon", "dt", "window_time"), lambda v: v > 0, "> 0")
    _require(cfg, ("safety_margin", "mover_margin"), lambda v: v >= 0, ">= 0")
    _require(cfg, ("n_speed", "n_steer", "n_ego_discs"), lambda v: int(v) == v and v >= 1,
             "a positive integer")
    if cfg.horizon < cfg.dt:  # type: ignore[attr-defined]
        raise ValueError(f"{type(cfg).__name__}.horizon ({cfg.horizon}) must be >= dt ({cfg.dt})")  # type: ignore


@dataclass(frozen=True)
class DWAConfig:
    """What both DWAs share: sampling, horizon and the admissibility test.

    ``n_speed × n_steer`` commands are sampled over the dynamic window (reachable within
    ``window_time`` s), each rolled out ``horizon`` s at ``dt`` plus a braking tail; a rollout whose
    car discs come within ``safety_margin`` m of a static obstacle, or within ``safety_margin +
    mover_margin`` m of a moving one, is inadmissible.
    """

    n_speed: int = 11
    """Speeds sampled across the dynamic window."""
    n_steer: int = 21
    """Steering angles sampled across the dynamic window."""
    horizon: float = 2.0
    """Each command is rolled out this long (s), then braked to a stop."""
    dt: float = 0.1
    """Rollout time step (s)."""
    window_time: float = 0.5
    """The dynamic window: commands reachable within this time (s) at the acceleration and
    steering-rate limits."""
    safety_margin: float = 0.05
    """A rollout whose car discs come within this gap (m) of any obstacle is inadmissible."""
    mover_margin: float = 0.1
    """Extra gap (m) kept from a moving obstacle."""
    n_ego_discs: int = 2
    """Discs covering the car along its length."""

    def __post_init__(self) -> None:
        _check_config(self)

    @property
    def steps(self) -> int:
        return int(round(self.horizon / self.dt))


@dataclass(frozen=True)
class ImprovedDWAConfig(DWAConfig):
    """The paper's improved DWA (Eq. 9–13): ``G = α·A + μ·S + λ·V + η·θ`` with the adaptive σ of
    Eq. 13 read as a weight shift with the local obstacle density ρ:
    ``μ_eff = μ(1 + κρ)``, ``λ_eff = λ(1 − min(κ, 1)ρ)`` (:meth:`effective_weights`)."""

    alpha: float = 1.0
    """α, the weight of the goal direction A (Eq. 11, 13)."""
    mu: float = 0.25
    """μ, the weight of the safety term S (Eq. 12, 13)."""
    lam: float = 0.8
    """λ, the weight of the speed term V (Eq. 9, 13)."""
    eta: float = 0.4
    """η, the weight of the path heading θ (Eq. 10, 13)."""
    sigma_s: float = 0.3
    """σ_s, the perception range of the safety term S (Eq. 12, m)."""
    theta_max: float = math.pi / 2
    """The heading deviation from the path that scores θ = 0 (Eq. 10, rad)."""
    density_radius: float = 2.0
    """Radius (m) of the disc round the car whose covered fraction is the density ρ (Eq. 13)."""
    density_gain: float = 0.5
    """κ, how far the density ρ shifts weight from speed to safety (Eq. 13)."""
    lookahead: float = 1.0
    """Each rollout's local goal lies this far (m) along the path beyond its end's projection
    (θ_g of Eq. 11)."""
    mover_margin_growth: float = 0.03
    """The margin kept from a predicted mover widens by this much per second of prediction (m/s;
    its future is uncertain)."""
    rest_horizon: float = 3.0
    """Where a rollout's braking tail ends, the car must be able to stand this long (s) without a
    predicted mover reaching it (never stop in a mover's way); 0 = off."""
    predict_movers: bool = True
    """Predict the movers at the rollouts' future instants (else they are seen frozen)."""
    yield_gap: float = 0.4
    """A mover that yields to the car (``MovingObstacles.yields``) and has it in its way is
    predicted to stop this far (m) before it (:func:`planners.prediction.yield_stop_times`; the
    env's IDM jam distance ``traffic.idm_min_gap``), so the car neither flees from it nor refuses
    to stand where it will be met."""

    def __post_init__(self) -> None:
        super().__post_init__()
        _require(self, ("alpha", "lam", "eta"), lambda v: 0.0 <= v <= 1.0, "in [0, 1] (paper §2.2.4)")
        _require(self, ("mu",), lambda v: v >= 0, ">= 0 (paper §2.2.4)")
        _require(self, ("sigma_s", "theta_max", "density_radius", "lookahead"), lambda v: v > 0, "> 0")
        _require(self, ("density_gain", "mover_margin_growth", "rest_horizon", "yield_gap"),
                 lambda v: v >= 0, ">= 0")

    def effective_weights(self, density: float) -> np.ndarray:
        """``(α, μ_eff, λ_eff, η)`` at local obstacle density ``density`` ∈ [0, 1] (adaptive σ, Eq. 13)."""
        rho = min(max(float(density), 0.0), 1.0)
        mu = self.mu * (1.0 + self.density_gain * rho)
        lam = self.lam * (1.0 - min(self.density_gain, 1.0) * rho)
        return np.array([self.alpha, mu, lam, self.eta], dtype=np.float64)


@dataclass(frozen=True)
class ClassicDWAConfig(DWAConfig):
    """Fox, Burgard & Thrun (1997): ``G = α·heading + β·dist + γ·velocity`` with fixed weights
    (ours: the paper gives no values for its A* + DWA baseline), each term normalised by its
    maximum over the admissible samples."""

    heading_weight: float = 2.0
    """α, the weight of the heading term: the alignment of the rollout's final heading with the
    bearing to its goal."""
    clearance_weight: float = 0.2
    """β, the weight of the dist term: the rollout's smallest gap to any obstacle."""
    velocity_weight: float = 0.2
    """γ, the weight of the velocity term: the commanded speed."""
    clearance_cap: float = 2.0
    """The dist term is capped at this gap (m)."""
    movers_as_static: bool = True
    """Movers are seen frozen at their current positions (what a range sensor shows); False: ignored."""
    lookahead: float = 1.0
    """The heading goal of each rollout lies this far (m) along the reference path beyond its end's
    projection (the same path tracking as the improved DWA's Eq. 11); 0 aims every rollout at the
    fixed look-ahead point the fusion passes as ``target``."""

    def __post_init__(self) -> None:
        super().__post_init__()
        _require(self, ("heading_weight", "clearance_weight", "velocity_weight"), lambda v: v >= 0, ">= 0")
        _require(self, ("clearance_cap",), lambda v: v > 0, "> 0")
        _require(self, ("lookahead",), lambda v: v >= 0, ">= 0")


# ---------------------------------------------------------------------------------------- result
@dataclass
class DWAResult:
    """One control step's outcome.

    ``command`` is the chosen ``(v, δ)``; ``best`` its sample index (``-1`` when nothing was
    admissible and the DWA brakes). Per sample: ``commands (n, 2)``, ``trajectories (n, steps, 5)``
    (the commanded part of each rollout), ``admissible (n,)``, ``scores (n,)`` (``-inf`` when
    inadmissible), ``terms (n, 4)`` — improved: A, S, V, θ; classic: heading, dist, velocity, 0 —
    and ``clearance (n,)`` the smallest gap to any obstacle along the rollout (m, negative = overlap).
    ``density`` is the local obstacle density ρ and ``weights`` the weights used; ``ttc (n,)`` the
    time of each rollout's first violation (``inf`` if admissible) and ``chosen`` the index of the
    command actually returned (the braking sample or an evasive one when ``best == -1``).
    """

    command: tuple[float, float]
    best: int
    commands: np.ndarray
    trajectories: np.ndarray
    admissible: np.ndarray
    scores: np.ndarray
    terms: np.ndarray
    clearance: np.ndarray
    density: float
    weights: np.ndarray
    ttc: np.ndarray
    chosen: int

    @property
    def braking(self) -> bool:
        """True when no rollout was admissible (stop and wait)."""
        return self.best < 0


# ---------------------------------------------------------------------------------------- kernels
@njit(cache=True)
def static_distance(blocked: np.ndarray, res: float, clearance: np.ndarray, px: float, py: float,
                    near: float) -> tuple[float, float]:
    """Distance (m) from the point ``(px, py)`` to the nearest blocked cell (outside the map counts as
    blocked; negative inside one) and a rigorous lower bound of it.

    Exact (point-to-square) when the lower bound is below ``near``; beyond it the bilinear
    interpolation of the distance transform minus half a cell, with the rigorous bound (the cell
    centre's ``clearance`` minus the point's offset and half a cell diagonal) beside it."""
    h, w = blocked.shape
    cx = int(np.floor(px / res))
    cy = int(np.floor(py / res))
    if cx < 0 or cy < 0 or cx >= w or cy >= h or blocked[cy, cx]:
        return -1.0, -1.0
    ccx = (cx + 0.5) * res
    ccy = (cy + 0.5) * res
    lower = clearance[cy, cx] - np.hypot(px - ccx, py - ccy) - _HALF_DIAG * res
    if lower <= near:
        # exact within `near` (capped just beyond it, so that "nothing within `near`" is > near)
        best = point_obstacle_distance(blocked, _SCAN, px, py, res, np.nextafter(near, np.inf))
        if best <= near:
            return best, best
        lower = near           # nothing within `near`: the true distance exceeds it
    # far field: bilinear distance transform minus half a cell (smooth, for the S term)
    return max(bilinear(clearance, res, px, py) - 0.5 * res, lower), lower


#: fine distance fields, one per grid (see :func:`distance_field`)
_FIELDS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
register_cache(lambda grid: _FIELDS.pop(grid, None))
#: fine-field spacing aimed at (m) and the largest field built (samples)
FIELD_SPACING = 0.025
FIELD_MAX_SAMPLES = 4_000_000


def distance_field(grid: GridMap) -> tuple[np.ndarray, float]:
    """A fine distance field of ``grid`` for O(1) static look-ups, cached per grid.

    The grid is upsampled ``k``-fold (spacing ``f = resolution / k`` ≈ ``FIELD_SPACING``) and its
    Euclidean distance transform taken (outside the map counts as blocked); stored is the distance
    from each fine sample to the nearest blocked fine sample minus ``f/2``, in metres. Bilinear
    look-ups of it are within ``0.92·f`` of the true distance to the blocked cells, which
    :func:`field_distance` subtracts for its lower bound. Returns ``(field, f)``, or an empty field
    when the map is too large for ``k >= 4`` (the exact cell scan of :func:`static_distance` is
    used then).
    """
    cached = _FIELDS.get(grid)
    if cached is not None:
        return cached
    from scipy.ndimage import distance_transform_edt

    h, w = grid.shape
    k = int(np.ceil(grid.resolution / FIELD_SPACING))
    k = min(k, int(np.sqrt(FIELD_MAX_SAMPLES / (h * w))))
    if k < 4:
        out = (np.empty((0, 0)), 0.0)
    else:
        f = grid.resolution / k
        fine = np.repeat(np.repeat(grid.blocked, k, axis=0), k, axis=1)
        free = np.pad(~fine, 1, constant_values=False)
        edt = distance_transform_edt(free)[1:-1, 1:-1] * f - 0.5 * f
        out = (np.ascontiguousarray(edt, dtype=np.float64), float(f))
    _FIELDS[grid] = out
    return out


@njit(cache=True)
def field_distance(field: np.ndarray, f: float, px: float, py: float) -> tuple[float, float]:
    """Bilinear look-up of a :func:`distance_field`: ``(estimate, rigorous lower bound)`` (m);
    ``(-1, -1)`` outside the map."""
    h, w = field.shape
    if px < 0.0 or py < 0.0 or px >= w * f or py >= h * f:
        return -1.0, -1.0
    v = bilinear(field, f, px, py)
    return v, v - 0.92 * f


@njit(cache=True)
def local_density(blocked: np.ndarray, res: float, x: float, y: float, radius: float,
                  mpos: np.ndarray, mrad: np.ndarray) -> float:
    """Fraction ρ ∈ [0, 1] of the disc of ``radius`` around ``(x, y)`` covered by blocked cells
    (outside the map counts as blocked) and moving discs — the density that drives the adaptive σ."""
    h, w = blocked.shape
    rc = int(np.ceil(radius / res))
    cx = int(np.floor(x / res))
    cy = int(np.floor(y / res))
    total = 0
    occ = 0
    r2 = radius * radius
    for yy in range(cy - rc, cy + rc + 1):
        for xx in range(cx - rc, cx + rc + 1):
            dx = (xx + 0.5) * res - x
            dy = (yy + 0.5) * res - y
            if dx * dx + dy * dy > r2:
                continue
            total += 1
            if xx < 0 or yy < 0 or xx >= w or yy >= h or blocked[yy, xx]:
                occ += 1
    area = max(total, 1) * res * res
    mover_area = 0.0
    for m in range(mpos.shape[0]):
        if np.hypot(mpos[m, 0] - x, mpos[m, 1] - y) < radius + mrad[m]:
            mover_area += np.pi * mrad[m] * mrad[m]
    return min(1.0, occ / max(total, 1) + mover_area / area)


# ---------------------------------------------------------------------------------------- kernel inputs
class Rollouts(NamedTuple):
    """How every command of the window is rolled out (one control step)."""

    steps: int                  # commanded steps: horizon / dt
    tail_steps: int             # at most this many braking steps after them (command v = 0)
    dt: float                   # s
    limits: np.ndarray          # VehicleParams.as_array(), for step_state
    disc_offsets: np.ndarray    # the car's covering discs, offsets along its heading (m)
    disc_radius: float          # their common radius (m)
    goal: np.ndarray            # (x, y, radius): a rollout within radius of the final goal has arrived


class StaticScene(NamedTuple):
    """The static obstacles: the grid and its distance look-ups."""

    blocked: np.ndarray         # (H, W) bool
    res: float                  # m per cell
    clearance: np.ndarray       # the grid's distance transform (m)
    field: np.ndarray           # the fine distance field of distance_field (empty: none)
    fres: float                 # its spacing (m)
    near: float                 # static distances are exact below this (disc-centre distance, m)
    far: float                  # and need no look-up while provably beyond this


class Admissibility(NamedTuple):
    """What makes a rollout inadmissible (module docstring, step 3)."""

    margin: float               # safety_margin: the gap kept from every obstacle (m)
    mover_margin: float         # extra gap kept from a mover (m)
    mover_growth: float         # ... growing by this per second of prediction (m/s)
    rest_horizon: float         # the car must rest this long where its braking tail ends (s; 0 = off)
    s_stop: float               # a stop line: arc length along the path (m; < 0 = none)


class Scoring(NamedTuple):
    """How admissible rollouts are scored (module docstring, step 4)."""

    mode: int                   # MODE_IMPROVED (Eq. 9-13) or MODE_CLASSIC (Fox et al.)
    weights: np.ndarray         # improved: (α, μ_eff, λ_eff, η); classic: (heading, dist, velocity, 0)
    sigma_s: float              # perception range of the safety term S (Eq. 12, m)
    theta_max: float            # heading deviation scoring 0 in θ (Eq. 10, rad)
    clearance_cap: float        # classic: cap of the dist term; both: range in which a mover matters
    v_max: float                # m/s (Eq. 9's normalisation; the car's reach)
    lookahead: float            # each rollout's local goal lies this far beyond its end's projection


class Buffers(NamedTuple):
    """Per-sample outputs, filled by :func:`_evaluate` (see :class:`DWAResult`)."""

    traj: np.ndarray            # (n, steps, 5)
    terms: np.ndarray           # (n, 4)
    gap: np.ndarray             # (n,)
    admissible: np.ndarray      # (n,) bool
    scores: np.ndarray          # (n,)
    ttc: np.ndarray             # (n,)


# ---------------------------------------------------------------------------------------- cost terms
@njit(cache=True)
def speed_term(v_c: float, v_max: float) -> float:
    """V = tanh(v_c / v_max) / tanh(1), the rollout's mean speed normalised so full speed scores 1
    (Eq. 9)."""
    return np.tanh(v_c / v_max) / _TANH1


@njit(cache=True)
def path_heading_term(theta_t: float, theta_p: float, theta_max: float) -> float:
    """θ = 1 − |θ_t − θ_p| / θ_max clipped at 0: the rollout's final heading against the reference
    path's tangent at its end's projection (Eq. 10)."""
    return max(0.0, 1.0 - abs(wrap_angle(theta_t - theta_p)) / theta_max)


@njit(cache=True)
def goal_direction_term(theta_t: float, theta_g: float) -> float:
    """A = 1 − |θ_t − θ_g| / π: the final heading against the bearing to the rollout's local goal
    (Eq. 11; also Fox et al.'s heading term)."""
    return 1.0 - abs(wrap_angle(theta_t - theta_g)) / np.pi


@njit(cache=True)
def safety_term(d_min: float, sigma_s: float) -> float:
    """S = 1 − exp(−d_min² / 2σ_s²), 0 at contact: low near obstacles, as Eq. 12's text says."""
    if d_min <= 0.0:
        return 0.0
    return 1.0 - np.exp(-d_min * d_min / (2.0 * sigma_s * sigma_s))


@njit(cache=True)
def _local_goal(path: np.ndarray, cum: np.ndarray, x: float, y: float, heading: float,
                lookahead: float) -> tuple[float, float, float]:
    """The local goal of a rollout ending at ``(x, y, heading)``: the path point ``lookahead`` m
    beyond the end's projection (Eq. 11's θ_g aims there), and the path tangent θ_p at the
    projection (Eq. 10)."""
    seg, s_end, _, tangent, _, _ = project_onto_polyline(path, cum, x, y, 0, path.shape[0])
    if seg < 0:
        tangent = heading
    gx, gy = point_at(path, cum, s_end + lookahead)
    return gx, gy, tangent


@njit(cache=True)
def _score(commands: np.ndarray, path: np.ndarray, cum: np.ndarray, target: np.ndarray, sc: Scoring,
           v_sum: np.ndarray, arrived: np.ndarray, steps: int, out: Buffers) -> None:
    """Fill ``out.terms`` of every admissible rollout from its final pose: improved A, S, V, θ
    (Eq. 11, 12, 9, 10); classic heading, dist, velocity, 0 (Fox et al.). A rollout that arrived
    at the goal before the horizon is aligned by definition. Inadmissible rollouts get zero terms
    and score ``-inf``."""
    # the tuples' fields read in the loop, bound once (each read of an array field is counted)
    traj, terms, gap, admissible, scores = out.traj, out.terms, out.gap, out.admissible, out.scores
    mode, sigma_s, theta_max, cap, v_max, lookahead = (sc.mode, sc.sigma_s, sc.theta_max, sc.clearance_cap,
                                                        sc.v_max, sc.lookahead)
    for i in range(commands.shape[0]):
        if not admissible[i]:
            scores[i] = -np.inf
            for q in range(4):
                terms[i, q] = 0.0
            continue
        ex, ey, eth = traj[i, steps - 1, 0], traj[i, steps - 1, 1], traj[i, steps - 1, 2]
        d_min = gap[i]
        early = arrived[i] < steps
        if mode == MODE_IMPROVED:
            gx, gy, tangent = _local_goal(path, cum, ex, ey, eth, lookahead)
            terms[i, 0] = goal_direction_term(eth, np.arctan2(gy - ey, gx - ex))    # A, Eq. 11
            terms[i, 1] = safety_term(d_min, sigma_s)                               # S, Eq. 12
            terms[i, 2] = speed_term(v_sum[i] / arrived[i], v_max)                  # V, Eq. 9
            terms[i, 3] = path_heading_term(eth, tangent, theta_max)                # θ, Eq. 10
            if early:
                terms[i, 0] = 1.0
                terms[i, 3] = 1.0
        else:
            if lookahead > 0.0:     # the tracker's local goal of this rollout, as for Eq. 11
                gx, gy, _ = _local_goal(path, cum, ex, ey, eth, lookahead)
            else:
                gx, gy = target[0], target[1]
            terms[i, 0] = 1.0 if early else goal_direction_term(eth, np.arctan2(gy - ey, gx - ex))  # heading
            terms[i, 1] = min(max(d_min, 0.0), cap)                                               # dist
            terms[i, 2] = commands[i, 0]                                                          # velocity
            terms[i, 3] = 0.0


@njit(cache=True)
def _choose(sc: Scoring, out: Buffers) -> int:
    """Combine the terms into ``G`` and return the best admissible sample (-1 if none): Eq. 13's
    ``G = α·A + μ·S + λ·V + η·θ`` (improved), or Fox et al.'s sum of terms each divided by its
    maximum over the admissible samples (classic)."""
    weights, terms, admissible, scores = sc.weights, out.terms, out.admissible, out.scores
    n = scores.shape[0]
    norm = np.ones(4)
    if sc.mode == MODE_CLASSIC:
        for q in range(3):
            mx = 0.0
            for i in range(n):
                if admissible[i] and terms[i, q] > mx:
                    mx = terms[i, q]
            norm[q] = mx if mx > 0.0 else 1.0
    best = -1
    best_score = -np.inf
    for i in range(n):
        if not admissible[i]:
            continue
        g = 0.0
        for q in range(4):
            g += weights[q] * terms[i, q] / norm[q]
        scores[i] = g
        if g > best_score:
            best_score = g
            best = i
    return best


# ---------------------------------------------------------------------------------------- admissibility
@njit(cache=True)
def _relevant_movers(state: np.ndarray, ro: Rollouts, mv: MoverForecast, ad: Admissibility,
                     sc: Scoring) -> np.ndarray:
    """``relevant[k, m]``: mover disc ``m`` can come within ``clearance_cap`` of the car at step ``k``
    (the car moves at most ``v_max·t`` from where it is), so far movers cost nothing in the rollouts."""
    mpos, mrad, mpred, predicted = mv.pos, mv.rad, mv.pred, mv.predicted
    nm = mpos.shape[0]
    nk = ro.steps + ro.tail_steps
    reach = ro.disc_radius + np.abs(ro.disc_offsets).max() + ad.margin
    relevant = np.zeros((nk, nm), np.bool_)
    for m in range(nm):
        for k in range(nk):
            t = (k + 1) * ro.dt
            qx = mpred[k, m, 0] if predicted else mpos[m, 0]
            qy = mpred[k, m, 1] if predicted else mpos[m, 1]
            d0 = np.hypot(qx - state[0], qy - state[1])
            relevant[k, m] = (d0 - mrad[m] - reach - ad.mover_margin - ad.mover_growth * t
                              <= sc.v_max * t + sc.clearance_cap)
    return relevant


@njit(cache=True)
def _roll_out(state: np.ndarray, commands: np.ndarray, ro: Rollouts, st: StaticScene, mv: MoverForecast,
              ad: Admissibility, relevant: np.ndarray, out: Buffers, v_sum: np.ndarray, arrived: np.ndarray,
              ends: np.ndarray) -> None:
    """Roll every command ``(v, δ)`` out from ``state`` for ``steps`` and then its braking tail, into
    ``out.traj``, checking the car's discs against the static and the predicted moving obstacles at
    every instant.

    Fills ``out.admissible`` (no disc came within ``margin`` of an obstacle), ``out.ttc`` (the time
    of the first violation, ``inf`` if none), ``out.gap`` (the smallest gap over the commanded
    steps), ``v_sum`` (the sum of speeds over them), ``arrived`` (the step at which the rollout
    reached the goal, ``steps`` if it did not) and ``ends`` (the last pose, where the car rests).
    """
    # the tuples' fields read in the loops, bound once (each read of an array field is counted)
    offsets, radius, limits, dt, goal = ro.disc_offsets, ro.disc_radius, ro.limits, ro.dt, ro.goal
    steps, tail_steps = ro.steps, ro.tail_steps
    blocked, res, clearance = st.blocked, st.res, st.clearance
    field, fres, near, far = st.field, st.fres, st.near, st.far
    mpos, mrad, mpred, mscale, predicted = mv.pos, mv.rad, mv.pred, mv.scale, mv.predicted
    margin, mover_margin, mover_growth = ad.margin, ad.mover_margin, ad.mover_growth
    traj, ttc, gap, admissible = out.traj, out.ttc, out.gap, out.admissible
    nd = offsets.shape[0]
    nm = mpos.shape[0]
    use_field = field.shape[0] > 1
    kappa = np.tan(limits[4]) / limits[0]
    bound = radius + np.abs(offsets).max()      # the car's bounding circle
    cur = np.empty(5)
    budget = np.empty(nd)
    dx_ = np.empty(nd)
    dy_ = np.empty(nd)
    dd_ = np.empty(nd)
    for i in range(commands.shape[0]):
        v, delta = commands[i, 0], commands[i, 1]
        cur[:] = state
        ok = True
        t_bad = np.inf
        dmin = np.inf
        vsum = 0.0
        budget[:] = -1.0
        arr = steps
        for k in range(steps + tail_steps):
            if goal[2] > 0.0 and np.hypot(cur[0] - goal[0], cur[1] - goal[1]) <= goal[2] and k > 0:
                arr = min(k, steps)
                for q in range(k, steps):
                    traj[i, q, :] = cur
                break
            if k < steps:
                step_state(cur, v, delta, limits, dt, cur)
                traj[i, k, :] = cur
                vsum += cur[3]
            else:
                if cur[3] == 0.0:
                    break
                step_state(cur, 0.0, delta, limits, dt, cur)   # braking tail
            t = (k + 1) * dt
            c = np.cos(cur[2])
            s = np.sin(cur[2])
            travel = abs(cur[3]) * dt
            grow = mover_margin + mover_growth * t
            dmax = -np.inf
            for j in range(nd):
                px = cur[0] + offsets[j] * c
                py = cur[1] + offsets[j] * s
                dx_[j] = px
                dy_[j] = py
                # static gap; skipped while a rigorous lower bound keeps the disc beyond `far`
                budget[j] -= travel * (1.0 + abs(offsets[j]) * kappa)
                if budget[j] > 0.0:
                    dj = far + budget[j] - radius
                else:
                    if use_field:
                        val, low = field_distance(field, fres, px, py)
                    else:
                        val, low = static_distance(blocked, res, clearance, px, py, near)
                    budget[j] = low - far
                    dj = val - radius
                dd_[j] = dj
                if dj > dmax:
                    dmax = dj
            # moving obstacles at the same future instant t (constant velocity); the mover's extra
            # margin `grow` widens with the prediction time (its future is uncertain) and the gap
            # is reported net of it, so S sees it too. A mover that cannot come closer than the
            # largest disc gap so far (tested against the car's bounding circle) is skipped.
            for m in range(nm):
                if not relevant[k, m]:
                    continue
                if predicted:
                    mx = mpred[k, m, 0]
                    my = mpred[k, m, 1]
                else:
                    mx = mpos[m, 0]
                    my = mpos[m, 1]
                grow_m = grow * mscale[m]
                lim = dmax + mrad[m] + bound + grow_m
                ex = mx - cur[0]
                ey = my - cur[1]
                if lim > 0.0 and ex * ex + ey * ey >= lim * lim:
                    continue
                for j in range(nd):
                    qx = mx - dx_[j]
                    qy = my - dy_[j]
                    dm = np.sqrt(qx * qx + qy * qy) - mrad[m] - radius - grow_m
                    if dm < dd_[j]:
                        dd_[j] = dm
            for j in range(nd):
                d = dd_[j]
                if d < margin and ok:
                    ok = False
                    t_bad = t
                if k < steps and d < dmin:
                    dmin = d
            if not ok:
                break
        admissible[i] = ok
        ttc[i] = t_bad
        gap[i] = dmin
        v_sum[i] = vsum
        arrived[i] = arr
        ends[i, :] = cur


@njit(cache=True)
def _rest_and_stop(path: np.ndarray, cum: np.ndarray, ro: Rollouts, mv: MoverForecast, ad: Admissibility,
                   arrived: np.ndarray, ends: np.ndarray, out: Buffers) -> None:
    """The checks at the end of each admissible rollout's braking tail (pose ``ends[i]`` at time
    ``t_end``), which make it inadmissible (``out.ttc`` the time of the violation):

    * resting safely: no predicted mover may come within ``margin`` of the resting car within
      ``rest_horizon`` s (closest approach of a constant-velocity mover to the resting discs; only
      for movers that are predicted, and rollouts that did not arrive at the goal);
    * the stop line: the car must come to rest before arc length ``s_stop`` along ``path``.
    """
    offsets, radius, steps, nk = ro.disc_offsets, ro.disc_radius, ro.steps, ro.steps + ro.tail_steps
    mpred, mvel, mrad, mscale = mv.pred, mv.vel, mv.rad, mv.scale
    margin, mover_margin, mover_growth, s_stop = ad.margin, ad.mover_margin, ad.mover_growth, ad.s_stop
    admissible, ttc = out.admissible, out.ttc
    rest_horizon = ad.rest_horizon if mv.predicted else 0.0
    nm = mrad.shape[0]
    t_end = nk * ro.dt
    for i in range(ends.shape[0]):
        if not admissible[i]:
            continue
        pose = ends[i]
        ok = True
        if rest_horizon > 0.0 and nm > 0 and arrived[i] == steps:
            c = np.cos(pose[2])
            s = np.sin(pose[2])
            for j in range(offsets.shape[0]):
                px = pose[0] + offsets[j] * c
                py = pose[1] + offsets[j] * s
                for m in range(nm):
                    rx = mpred[nk - 1, m, 0] - px
                    ry = mpred[nk - 1, m, 1] - py
                    vx, vy = mvel[m, 0], mvel[m, 1]
                    vv = vx * vx + vy * vy
                    tau = 0.0 if vv <= 0.0 else min(max(-(rx * vx + ry * vy) / vv, 0.0), rest_horizon)
                    qx = rx + vx * tau
                    qy = ry + vy * tau
                    grow = (mover_margin + mover_growth * (t_end + tau)) * mscale[m]
                    if ok and np.sqrt(qx * qx + qy * qy) - mrad[m] - radius - grow < margin:
                        ok = False
                        ttc[i] = t_end + tau
        # stop line: the car must come to rest (end of the braking tail) before arc length s_stop
        if ok and s_stop >= 0.0:
            s_fin = project_onto_polyline(path, cum, pose[0], pose[1], 0, path.shape[0])[1]
            if s_fin > s_stop:
                ok = False
                ttc[i] = t_end
        admissible[i] = ok


# ---------------------------------------------------------------------------------------- the pass
@njit(cache=True)
def _evaluate(state: np.ndarray, commands: np.ndarray, path: np.ndarray, target: np.ndarray,
              ro: Rollouts, st: StaticScene, mv: MoverForecast, ad: Admissibility, sc: Scoring,
              out: Buffers) -> int:
    """Roll out, check and score every command in one compiled pass (see the module docstring);
    fills ``out`` and returns the best admissible index or -1.

    ``path`` is the stretch of the reference path ahead (θ_p of Eq. 10, the local goals of Eq. 11
    and the stop line's arc length), ``target`` the classic DWA's fixed goal when its
    ``lookahead`` is 0. A rollout that arrives at ``ro.goal`` is checked and scored only up to that
    instant (the episode ends there). ``out.ttc`` is each rollout's first violation (``inf`` if
    admissible).
    """
    n = commands.shape[0]
    cum = arc_lengths(path)
    v_sum = np.empty(n)
    arrived = np.empty(n, np.int64)
    ends = np.empty((n, 5))
    relevant = _relevant_movers(state, ro, mv, ad, sc)
    _roll_out(state, commands, ro, st, mv, ad, relevant, out, v_sum, arrived, ends)    # steps 2-3
    _rest_and_stop(path, cum, ro, mv, ad, arrived, ends, out)                            # step 3
    _score(commands, path, cum, target, sc, v_sum, arrived, ro.steps, out)                # step 4
    return _choose(sc, out)                                                              # Eq. 13


@njit(cache=True)
def _evaluate_fields(state: np.ndarray, commands: np.ndarray, path: np.ndarray, target: np.ndarray,
                     ro: tuple, st: tuple, mv: tuple, ad: tuple, sc: tuple, out: tuple) -> int:
    """:func:`_evaluate` called from Python, each named tuple passed as the plain tuple of its fields
    and named again here: numba's dispatcher types a plain tuple in compiled code, but a NamedTuple
    argument in Python on every call."""
    return _evaluate(state, commands, path, target, Rollouts(*ro), StaticScene(*st), MoverForecast(*mv),
                     Admissibility(*ad), Scoring(*sc), Buffers(*out))


# ---------------------------------------------------------------------------------------- helpers
def ego_discs(vehicle: VehicleParams, n: int) -> tuple[np.ndarray, float]:
    """Offsets along the heading (m) and common radius of ``n`` discs covering the car's rectangle."""
    hl, hw = 0.5 * vehicle.length, 0.5 * vehicle.width
    seg = hl / n
    offsets = -hl + seg * (2 * np.arange(n) + 1)
    return offsets.astype(np.float64), float(np.hypot(seg, hw))



class _DWABase:
    """Shared machinery: window sampling, the compiled rollout pass, braking fallback."""

    mode: int = MODE_IMPROVED
    config_type: type[DWAConfig] = DWAConfig

    def __init__(self, vehicle: VehicleParams | None = None, config: DWAConfig | None = None) -> None:
        if config is not None and not isinstance(config, self.config_type):
            want = self.config_type.__name__
            raise ValueError(f"{type(self).__name__} needs {'an' if want[0] in 'AEIOU' else 'a'} {want}, "
                             f"got {type(config).__name__}")
        self.vehicle = vehicle or VehicleParams()
        self.config = config or self.config_type()
        self._limits = self.vehicle.as_array()
        self._offsets, self._disc_radius = ego_discs(self.vehicle, self.config.n_ego_discs)
        steps_to_stop = self.vehicle.max_speed / (self.vehicle.max_accel * self.config.dt)
        self._tail = int(np.ceil(steps_to_stop)) + 1
        n = self.config.n_speed * self.config.n_steer + 1
        steps = self.config.steps
        self._traj = np.empty((n, steps, 5))
        self._terms = np.empty((n, 4))
        self._gap = np.empty(n)
        self._adm = np.empty(n, np.bool_)
        self._scores = np.empty(n)
        self._ttc = np.empty(n)
        # what every control step reads the same: the commanded steps, the rollout instants (those,
        # then the longest braking tail), the car's half extents, the static look-up distances
        self._steps = steps
        self._times = self.config.dt * np.arange(1, steps + self._tail + 1)
        self._half = (0.5 * self.vehicle.length, 0.5 * self.vehicle.width)
        self._near, self._far = self._near_far()

    @property
    def n_samples(self) -> int:
        """Commands evaluated per step: the window's ``n_speed × n_steer`` plus the braking command."""
        return self.config.n_speed * self.config.n_steer + 1

    def window(self, state: np.ndarray) -> np.ndarray:
        """The commands of the dynamic window around ``state``'s (v, δ): ``n_speed × n_steer`` samples,
        then the braking command ``(0, δ₀)`` (index ``-1``)."""
        veh, cfg = self.vehicle, self.config
        v0, d0 = float(state[3]), float(state[4])
        v_lo = max(veh.min_speed, v0 - veh.max_accel * cfg.window_time)
        v_hi = min(veh.max_speed, v0 + veh.max_accel * cfg.window_time)
        d_lo = max(-veh.max_steer, d0 - veh.max_steer_rate * cfg.window_time)
        d_hi = min(veh.max_steer, d0 + veh.max_steer_rate * cfg.window_time)
        vs = np.linspace(v_lo, v_hi, cfg.n_speed)
        ds = np.linspace(d_lo, d_hi, cfg.n_steer)
        cmd = np.empty((vs.size * ds.size + 1, 2))
        cmd[:-1, 0] = np.repeat(vs, ds.size)
        cmd[:-1, 1] = np.tile(ds, vs.size)
        cmd[-1] = (self._stop_speed, d0)
        return cmd

    @property
    def _stop_speed(self) -> float:
        return min(max(self.vehicle.min_speed, 0.0), self.vehicle.max_speed)

    @property
    def _predicts(self) -> bool:
        """Whether the movers are predicted (else seen frozen where they are now)."""
        raise NotImplementedError

    def _near_far(self) -> tuple[float, float]:
        """Disc-centre distances below which static distances are exact, and beyond which they need
        no look-up (:class:`StaticScene`)."""
        raise NotImplementedError

    def _admissibility(self, s_stop: float) -> Admissibility:
        raise NotImplementedError

    def _scoring(self, density: float) -> Scoring:
        raise NotImplementedError

    def control(self, state: np.ndarray, grid: GridMap, target: np.ndarray,
                path: np.ndarray | None = None, movers: MovingObstacles | None = None,
                goal: np.ndarray | None = None, goal_radius: float = 0.0,
                stop_at: float | None = None) -> DWAResult:
        """Choose the command for one control step.

        ``state`` is the car's ``(x, y, φ, v, δ)``; ``target`` the look-ahead point (m) beyond the
        rollouts (the classic DWA's goal; the end of ``path`` when ``path`` is omitted); ``path``
        ``(M, 2)`` the stretch of the reference path ahead of the car (θ_p of Eq. 10 and the local
        goals of Eq. 11; ``None`` → the segment car → target); ``movers`` the moving obstacles now;
        ``goal``/``goal_radius``: the final goal, where rollouts count as arrived; ``stop_at``: a stop
        line (arc length along ``path`` from its first point) the car must not pass.
        """
        state = np.ascontiguousarray(state, dtype=np.float64).reshape(5)
        target = np.ascontiguousarray(target, dtype=np.float64).reshape(2)
        if not (np.all(np.isfinite(state)) and np.all(np.isfinite(target))):
            raise ValueError("DWA.control: state and target must be finite")
        if path is None or len(path) < 2:
            path = np.stack([state[:2], target])
        path = np.ascontiguousarray(path, dtype=np.float64).reshape(-1, 2)
        mv = forecast(movers, state, self._half, self._times, float(getattr(self.config, "yield_gap", 0.4)),
                      self._predicts)
        density = local_density(grid.blocked, grid.resolution, state[0], state[1],
                                getattr(self.config, "density_radius", 2.0), mv.pos, mv.rad)
        goal3 = np.zeros(3)
        if goal is not None and goal_radius > 0:
            goal3[:2] = np.asarray(goal, dtype=np.float64).reshape(2)
            goal3[2] = goal_radius
        ro = Rollouts(self._steps, self._tail, float(self.config.dt), self._limits, self._offsets,
                      self._disc_radius, goal3)
        field, fres = distance_field(grid)
        st = StaticScene(grid.blocked, float(grid.resolution), grid.clearance, field, float(fres), self._near,
                         self._far)
        ad = self._admissibility(-1.0 if stop_at is None else max(float(stop_at), 0.0))
        sc = self._scoring(density)
        commands = self.window(state)
        out = Buffers(self._traj, self._terms, self._gap, self._adm, self._scores, self._ttc)
        best = _evaluate_fields(state, commands, path, target, tuple(ro), tuple(st), tuple(mv), tuple(ad),
                                tuple(sc), tuple(out))
        chosen = best
        if best < 0:
            chosen = self._fallback()
        command = (float(commands[chosen, 0]), float(commands[chosen, 1]))
        return DWAResult(command, int(best), commands, self._traj.copy(), self._adm.copy(),
                         self._scores.copy(), self._terms.copy(), self._gap.copy(), float(density),
                         sc.weights, self._ttc.copy(), int(chosen))

    def _fallback(self) -> int:
        """Nothing admissible: brake and wait (the braking sample, index ``-1``) — unless a mover is
        predicted to run into the braking car sooner than into some other rollout; then evade along
        the rollout whose first violation comes latest (the first such sample on ties)."""
        ttc = self._ttc
        brake = len(ttc) - 1
        latest = ttc.max()
        if ttc[brake] >= latest - 1e-9:
            return brake
        return int(np.flatnonzero(ttc >= latest - 1e-9)[0])


class ImprovedDWA(_DWABase):
    """The paper's improved DWA (Eq. 9–13, terms V, θ, A, S; adaptive σ as a density weight shift)
    with moving obstacles predicted at the rollouts' future instants. See the module docstring."""

    mode = MODE_IMPROVED
    config: ImprovedDWAConfig
    config_type = ImprovedDWAConfig

    @property
    def _predicts(self) -> bool:
        return bool(self.config.predict_movers)

    def _near_far(self) -> tuple[float, float]:
        cfg = self.config
        near = self._disc_radius + cfg.safety_margin + max(0.25, cfg.sigma_s)    # exact below
        far = max(near, self._disc_radius + 4.0 * cfg.sigma_s)    # S(4σ) > 0.9996: saturated
        return float(near), float(far)

    def _admissibility(self, s_stop: float) -> Admissibility:
        cfg = self.config
        return Admissibility(margin=float(cfg.safety_margin), mover_margin=float(cfg.mover_margin),
                             mover_growth=float(cfg.mover_margin_growth),
                             rest_horizon=float(cfg.rest_horizon), s_stop=s_stop)

    def _scoring(self, density: float) -> Scoring:
        cfg = self.config
        return Scoring(mode=MODE_IMPROVED, weights=cfg.effective_weights(density), sigma_s=float(cfg.sigma_s),
                       theta_max=float(cfg.theta_max), clearance_cap=3.0 * float(cfg.sigma_s),
                       v_max=float(self.vehicle.max_speed), lookahead=float(cfg.lookahead))


class ClassicDWA(_DWABase):
    """Fox, Burgard & Thrun (1997): heading + clearance + velocity, fixed weights, no motion model
    for movers (seen frozen where they are now). The local planner of the "A* + DWA" baseline."""

    mode = MODE_CLASSIC
    config: ClassicDWAConfig
    config_type = ClassicDWAConfig

    def control(self, state, grid, target, path=None, movers=None, goal=None,  # noqa: D102
                goal_radius=0.0, stop_at=None) -> DWAResult:
        if not self.config.movers_as_static:
            movers = None
        return super().control(state, grid, target, path, movers, goal, goal_radius, stop_at)

    @property
    def _predicts(self) -> bool:
        return False

    def _near_far(self) -> tuple[float, float]:
        cfg = self.config
        near = self._disc_radius + cfg.safety_margin + 0.25
        far = max(near, self._disc_radius + cfg.clearance_cap)    # dist term capped there
        return float(near), float(far)

    def _admissibility(self, s_stop: float) -> Admissibility:
        cfg = self.config
        return Admissibility(margin=float(cfg.safety_margin), mover_margin=float(cfg.mover_margin),
                             mover_growth=0.0, rest_horizon=0.0, s_stop=s_stop)

    def _scoring(self, density: float) -> Scoring:
        cfg = self.config
        weights = np.array([cfg.heading_weight, cfg.clearance_weight, cfg.velocity_weight, 0.0])
        return Scoring(mode=MODE_CLASSIC, weights=weights, sigma_s=1.0, theta_max=1.0,
                       clearance_cap=float(cfg.clearance_cap), v_max=float(self.vehicle.max_speed),
                       lookahead=float(cfg.lookahead))
