"""Kinematic bicycle model (paper §2.2.1, Eq. 8) with actuator limits.

    ẋ = v cos φ,   ẏ = v sin φ,   φ̇ = v tan δ / L                                   (Eq. 8)

The state is ``(x, y, φ, v, δ)``. A command ``(v_cmd, δ_cmd)`` is tracked within one step at
most at the acceleration limit and the steering-rate limit, and clipped to the speed and
steering-angle limits; the pose is then integrated with the midpoint heading. The env integrates
the ego car with :func:`step_state` and the DWA predicts with :func:`rollout`, which calls the same
compiled function, so the expert's predictions match the simulation exactly.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numba import njit

from planners.geometry import box_corners, wrap_angle

#: index of each state component
X, Y, PHI, V, DELTA = range(5)


def _field(default: float, doc: str, lo: float, hi: float, lo_open: bool = False) -> Any:
    """A field with its documentation and the range a validated config accepts (the env's
    ``bjadwa_env.config`` reads ``doc``, ``lo``, ``hi`` and ``lo_open`` from its metadata)."""
    meta = {"doc": doc, "lo": lo, "hi": hi, "choices": None, "lo_open": lo_open}
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class VehicleParams:
    """Geometry and limits of the car (SI units; angles in radians).

    The one vehicle-parameter type: the env's config key ``vehicle`` is
    :class:`bjadwa_env.config.VehicleConfig`, this class with its fields validated as config keys
    (the ranges in each field's metadata). Constructed directly, it checks that the sizes and
    limits are positive and ``min_speed <= max_speed``."""

    wheelbase: float = _field(0.5, "wheelbase L (m)", lo=0.0, lo_open=True, hi=10.0)
    length: float = _field(0.7, "footprint length (m)", lo=0.0, lo_open=True, hi=10.0)
    width: float = _field(0.4, "footprint width (m)", lo=0.0, lo_open=True, hi=5.0)
    max_speed: float = _field(1.0, "largest commanded speed (m/s)", lo=0.0, lo_open=True, hi=50.0)
    min_speed: float = _field(0.0, "smallest commanded speed (m/s; < 0 allows reversing)", lo=-50.0, hi=50.0)
    max_accel: float = _field(1.0, "acceleration limit (m/s^2)", lo=0.0, lo_open=True, hi=1000.0)
    max_steer: float = _field(0.6, "steering-angle limit (rad)", lo=0.0, lo_open=True, hi=1.5)
    max_steer_rate: float = _field(1.5, "steering-rate limit (rad/s)", lo=0.0, lo_open=True, hi=1000.0)

    def __post_init__(self) -> None:
        for name in ("wheelbase", "length", "width", "max_speed", "max_accel", "max_steer",
                     "max_steer_rate"):
            val = getattr(self, name)
            if not (np.isfinite(val) and val > 0):
                raise ValueError(f"VehicleParams.{name} must be > 0, got {val}")
        if not (np.isfinite(self.min_speed) and self.min_speed <= self.max_speed):
            raise ValueError(
                f"VehicleParams.min_speed must be <= max_speed, got {self.min_speed}"
            )
        if self.max_steer >= np.pi / 2:
            raise ValueError(f"VehicleParams.max_steer must be < pi/2, got {self.max_steer}")

    @property
    def max_curvature(self) -> float:
        """κ_max = tan(δ_max) / L: the tightest turn the car can drive."""
        return float(np.tan(self.max_steer) / self.wheelbase)

    @property
    def radius(self) -> float:
        """Radius of the disc circumscribing the footprint (centred on the reference point)."""
        return float(0.5 * np.hypot(self.length, self.width))

    def as_array(self) -> np.ndarray:
        """Packed limits for the compiled kernels."""
        return np.array(
            [self.wheelbase, self.max_speed, self.min_speed, self.max_accel, self.max_steer,
             self.max_steer_rate],
            dtype=np.float64,
        )


@njit(cache=True)
def _clip(a: float, lo: float, hi: float) -> float:
    return lo if a < lo else (hi if a > hi else a)


@njit(cache=True)
def step_state(state: np.ndarray, v_cmd: float, delta_cmd: float, limits: np.ndarray,
               dt: float, out: np.ndarray) -> None:
    """Advance ``state`` (5,) by one step ``dt`` under the command into ``out`` (may alias)."""
    wheelbase, vmax, vmin, amax, dmax, ddmax = (
        limits[0], limits[1], limits[2], limits[3], limits[4], limits[5])
    v0 = state[3]
    d0 = state[4]
    v_target = _clip(v_cmd, vmin, vmax)
    d_target = _clip(delta_cmd, -dmax, dmax)
    v1 = v0 + _clip(v_target - v0, -amax * dt, amax * dt)
    d1 = d0 + _clip(d_target - d0, -ddmax * dt, ddmax * dt)
    dphi = v1 * np.tan(d1) / wheelbase * dt          # Eq. 8, φ̇ = v tan δ / L
    phi_mid = state[2] + 0.5 * dphi
    out[0] = state[0] + v1 * np.cos(phi_mid) * dt     # Eq. 8, ẋ = v cos φ
    out[1] = state[1] + v1 * np.sin(phi_mid) * dt     # Eq. 8, ẏ = v sin φ
    phi = state[2] + dphi
    out[2] = wrap_angle(phi)
    out[3] = v1
    out[4] = d1


@njit(cache=True)
def rollout(state: np.ndarray, commands: np.ndarray, steps: int, limits: np.ndarray,
            dt: float) -> np.ndarray:
    """Roll out each constant command ``commands[i] = (v, δ)`` for ``steps`` steps.

    Returns ``(n_commands, steps, 5)``: the state after each step.
    """
    n = commands.shape[0]
    traj = np.empty((n, steps, 5))
    cur = np.empty(5)
    for i in range(n):
        cur[:] = state
        for k in range(steps):
            step_state(cur, commands[i, 0], commands[i, 1], limits, dt, cur)
            traj[i, k, :] = cur
    return traj


def step(state: np.ndarray, command: tuple[float, float], params: VehicleParams,
         dt: float) -> np.ndarray:
    """Convenience wrapper: the next state (a new array) after one step."""
    out = np.empty(5)
    step_state(np.asarray(state, dtype=np.float64), float(command[0]), float(command[1]),
               params.as_array(), float(dt), out)
    return out


def footprint(state: np.ndarray, params: VehicleParams) -> np.ndarray:
    """The four corners ``(4, 2)`` of the car's rectangle, centred on ``(x, y)``
    (:func:`planners.geometry.box_corners`)."""
    out = np.empty((4, 2))
    box_corners(float(state[0]), float(state[1]), float(state[2]), 0.5 * params.length, 0.5 * params.width,
                out)
    return out
