"""Observation types (chosen by ``config.observation.type``, highway-env style).

``"flat"`` — one float32 ``Box`` of length ``6 + 2K + N`` (K = ``path_points``, N = ``lidar_beams``):

====================  =============================================================  ==========
index                 feature                                                        range
====================  =============================================================  ==========
0                     speed / max(|max_speed|, |min_speed|)                          [-1, 1]
1                     steering angle / max_steer                                     [-1, 1]
2                     lateral error to the reference path / max_tracking_error       [-1, 1] *
3                     heading error to the path tangent / π                          [-1, 1]
4, 5                  goal in the ego frame (forward, left) / map diagonal           [-1, 1] *
6 … 5+2K              next K reference points at arc length s + k·path_spacing,      [-1, 1] *
                      ego frame, / (K · path_spacing)
6+2K … 5+2K+N         lidar ranges / lidar_range, ray k at heading + 2πk/N            [0, 1]
====================  =============================================================  ==========

``*`` saturates at ±1 (clipped) beyond its scale. The ego frame is the world frame rotated by the
heading φ: x forward, y along the heading turned by +90° (for a car heading +x, ego y is world +y,
which is *down* the printed map, whose row 0 is at the top).

``"dict"`` — ``{"state": <the flat Box>, "movers": Box(-1, 1, (5·K_m,))}``: the K_m = ``movers``
nearest active movers, nearest first, row-major (5 values per mover, 1-D so that
stable-baselines3's ``MultiInputPolicy`` takes it without a warning): ``(x, y) / mover_range``
(ego frame, clipped),
``(vx, vy) / (2·max_speed)`` relative to the ego (ego frame, clipped), and 1.0 for a present row
(rows beyond the active count are all zeros).

``"conflict"`` — the ``"dict"`` observation plus ``"conflicts": Box(-1, 1, (7·K_m,))``: for the
same K_m movers in the same order, each predicted at constant velocity (its own, not relative)
against the ego's heading line (the ego-frame x axis; the corridor ``|y| ≤`` ego half width +
the mover's circumscribing radius), with T = ``conflict_horizon``:

=====  ========================================================================  ========
col    feature                                                                   range
=====  ========================================================================  ========
0      time until the mover enters the corridor / T (0: inside now)               [0, 1]
1      time until it leaves the corridor / T                                      [0, 1]
2      ego-frame x where it crosses the line (mid-crossing) / mover_range         [-1, 1]
3      1.0 if it enters the corridor within T, else 0                             {0, 1}
4      closing speed −(p·v_rel)/|p| / (2·max_speed)                               [-1, 1]
5      time of closest approach (relative motion) / T                             [0, 1]
6      distance at closest approach / mover_range                                 [0, 1]
=====  ========================================================================  ========

Times beyond T (or never) saturate at 1; a mover that has already crossed the line has columns
0, 1 at 1 and 2, 3 at 0. These are the quantities the expert's gap acceptance decides on
(``planners.fusion``: will a mover occupy the stretch ahead while the car would be there?), made
explicit for a learned policy (a time-to-conflict observation, highway-env's TTC in spirit).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from numba import njit

from bjadwa_env.config import ObservationConfig, VehicleConfig
from bjadwa_env.core.view import EnvView
from planners.geometry import point_at, wrap_angle


class FlatObservation:
    """The default float32 ``Box`` observation (layout in the module docstring).

    ``observe(env)`` reads the env only through its public, read-only ``env.view``
    (:class:`bjadwa_env.core.view.EnvView`); ``read(view)`` is the observation of a view."""

    def __init__(self, cfg: ObservationConfig, vehicle: VehicleConfig, diagonal: float):
        self.cfg = cfg
        self.k = cfg.path_points
        self.n = cfg.lidar_beams
        self.size = 6 + 2 * self.k + self.n
        self.scales = np.array([
            max(abs(vehicle.max_speed), abs(vehicle.min_speed)), vehicle.max_steer, cfg.max_tracking_error,
            np.pi, diagonal, max(self.k, 1) * cfg.path_spacing, cfg.lidar_range, cfg.path_spacing])
        low = -np.ones(self.size, dtype=np.float32)
        low[6 + 2 * self.k:] = 0.0
        self.box = spaces.Box(low, np.ones(self.size, dtype=np.float32), dtype=np.float32)

    @property
    def space(self) -> spaces.Space:
        return self.box

    def vector(self, view: EnvView) -> np.ndarray:
        """The flat ``Box`` vector of ``view``."""
        out = np.empty(self.size, dtype=np.float32)
        _flat(out, view.ego_state, view.goal, view.reference_path, view.path_arc_lengths, view.arc_length,
              view.lateral_error, view.path_heading, self.k, view.lidar, self.scales)
        return out

    def observe(self, env: Any) -> Any:
        """The observation of ``env`` now (through ``env.view``)."""
        return self.read(env.view)

    def read(self, view: EnvView) -> Any:
        return self.vector(view)


class DictObservation(FlatObservation):
    """``{"state": flat Box, "movers": (5·K_m,) Box}`` (see the module docstring)."""

    def __init__(self, cfg: ObservationConfig, vehicle: VehicleConfig, diagonal: float):
        super().__init__(cfg, vehicle, diagonal)
        self.km = cfg.movers
        v_scale = 2.0 * max(abs(vehicle.max_speed), abs(vehicle.min_speed))
        self.mover_scales = np.array([cfg.mover_range, v_scale])
        self.dict_space = spaces.Dict({
            "state": self.box,
            "movers": spaces.Box(-1.0, 1.0, (5 * self.km,), dtype=np.float32),
        })

    @property
    def space(self) -> spaces.Space:
        return self.dict_space

    def read(self, view: EnvView) -> Any:
        movers = np.zeros((self.km, 5), dtype=np.float32)
        t = view.traffic
        _nearest_movers(movers, view.ego_state, t.pos, t.vel, t.active, self.mover_scales)
        return {"state": self.vector(view), "movers": movers.reshape(-1)}


class ConflictObservation(DictObservation):
    """``{"state", "movers", "conflicts": (7·K_m,) Box}``: the ``"dict"`` observation plus each
    mover's time to conflict with the ego's heading line (see the module docstring)."""

    def __init__(self, cfg: ObservationConfig, vehicle: VehicleConfig, diagonal: float):
        super().__init__(cfg, vehicle, diagonal)
        self.conflict_params = np.array([0.5 * vehicle.width, cfg.conflict_horizon, cfg.mover_range,
                                         self.mover_scales[1]])
        self.dict_space = spaces.Dict({
            **self.dict_space.spaces,
            "conflicts": spaces.Box(-1.0, 1.0, (7 * self.km,), dtype=np.float32),
        })

    def read(self, view: EnvView) -> Any:
        obs = super().read(view)
        conflicts = np.zeros((self.km, 7), dtype=np.float32)
        t = view.traffic
        _mover_conflicts(conflicts, view.ego_state, t.pos, t.vel, t.active, t.radii(), self.conflict_params)
        obs["conflicts"] = conflicts.reshape(-1)
        return obs


OBSERVATION_TYPES = {"flat": FlatObservation, "dict": DictObservation, "conflict": ConflictObservation}


def observation_type(cfg: ObservationConfig, vehicle: VehicleConfig, diagonal: float) -> FlatObservation:
    return OBSERVATION_TYPES[cfg.type](cfg, vehicle, diagonal)


@njit(cache=True)
def _clip1(a: float) -> float:
    return -1.0 if a < -1.0 else (1.0 if a > 1.0 else a)


@njit(cache=True)
def _flat(out, state, goal, path, cum, s, lat, tan, k, lidar, scales):
    x, y, phi = state[0], state[1], state[2]
    c = np.cos(phi)
    sn = np.sin(phi)
    out[0] = _clip1(state[3] / scales[0])
    out[1] = _clip1(state[4] / scales[1])
    out[2] = _clip1(lat / scales[2])
    he = wrap_angle(phi - tan)
    out[3] = _clip1(he / scales[3])
    gx = goal[0] - x
    gy = goal[1] - y
    out[4] = _clip1((gx * c + gy * sn) / scales[4])
    out[5] = _clip1((-gx * sn + gy * c) / scales[4])
    for i in range(k):
        px, py = point_at(path, cum, s + (i + 1) * scales[7])
        px -= x
        py -= y
        out[6 + 2 * i] = _clip1((px * c + py * sn) / scales[5])
        out[7 + 2 * i] = _clip1((-px * sn + py * c) / scales[5])
    base = 6 + 2 * k
    for i in range(lidar.shape[0]):
        out[base + i] = min(1.0, lidar[i] / scales[6])


@njit(cache=True)
def _nearest_active(x, y, pos, active, k):
    """Indices of the (at most) ``k`` active movers nearest to ``(x, y)``, nearest first (stable)."""
    d2 = np.full(pos.shape[0], np.inf)
    for j in range(pos.shape[0]):
        if active[j]:
            d2[j] = (pos[j, 0] - x) ** 2 + (pos[j, 1] - y) ** 2
    return np.argsort(d2, kind="mergesort")[:min(k, int(active.sum()))]


@njit(cache=True)
def _nearest_movers(out, state, pos, vel, active, scales):
    x, y, phi = state[0], state[1], state[2]
    c = np.cos(phi)
    sn = np.sin(phi)
    evx = state[3] * c
    evy = state[3] * sn
    for r, j in enumerate(_nearest_active(x, y, pos, active, out.shape[0])):
        rx = pos[j, 0] - x
        ry = pos[j, 1] - y
        vx = vel[j, 0] - evx
        vy = vel[j, 1] - evy
        out[r, 0] = _clip1((rx * c + ry * sn) / scales[0])
        out[r, 1] = _clip1((-rx * sn + ry * c) / scales[0])
        out[r, 2] = _clip1((vx * c + vy * sn) / scales[1])
        out[r, 3] = _clip1((-vx * sn + vy * c) / scales[1])
        out[r, 4] = 1.0


@njit(cache=True)
def _mover_conflicts(out, state, pos, vel, active, radius, params):
    """Per mover (nearest first, as :func:`_nearest_movers`): time to conflict with the ego's
    heading line under constant velocity (columns in the module docstring)."""
    x, y, phi = state[0], state[1], state[2]
    c = np.cos(phi)
    sn = np.sin(phi)
    half_w, horizon, rng, v_scale = params[0], params[1], params[2], params[3]
    for r, j in enumerate(_nearest_active(x, y, pos, active, out.shape[0])):
        rx = pos[j, 0] - x
        ry = pos[j, 1] - y
        px = rx * c + ry * sn               # ego frame: forward, left
        py = -rx * sn + ry * c
        ux = vel[j, 0] * c + vel[j, 1] * sn  # the mover's own velocity in the ego frame
        uy = -vel[j, 0] * sn + vel[j, 1] * c
        w = half_w + radius[j]
        # entry and exit times of the corridor |y| <= w around the ego's heading line
        if abs(uy) < 1e-9:
            t_in, t_out = (0.0, np.inf) if abs(py) <= w else (np.inf, np.inf)
        elif uy > 0.0:
            t_in, t_out = (-w - py) / uy, (w - py) / uy
        else:
            t_in, t_out = (py - w) / -uy, (py + w) / -uy
        t_in = max(t_in, 0.0)
        crossing = t_out >= 0.0 and t_in < horizon
        if t_out < 0.0:
            t_in, t_out = np.inf, np.inf    # already crossed
        out[r, 0] = min(t_in / horizon, 1.0)
        out[r, 1] = min(t_out / horizon, 1.0)
        if crossing:
            t_mid = 0.5 * (t_in + min(t_out, horizon))
            out[r, 2] = _clip1((px + ux * t_mid) / rng)
            out[r, 3] = 1.0
        # relative motion: closing speed, time and distance of the closest approach
        vx = ux - state[3]
        vy = uy
        dist = np.sqrt(px * px + py * py)
        if dist > 1e-9:
            out[r, 4] = _clip1(-(px * vx + py * vy) / dist / v_scale)
        vv = vx * vx + vy * vy
        t_cpa = max(0.0, -(px * vx + py * vy) / vv) if vv > 1e-12 else 0.0
        t_cpa = min(t_cpa, horizon)
        qx = px + vx * t_cpa
        qy = py + vy * t_cpa
        out[r, 5] = t_cpa / horizon
        out[r, 6] = min(np.sqrt(qx * qx + qy * qy) / rng, 1.0)
