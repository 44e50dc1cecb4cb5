"""Kinematic bicycle model (paper §2.2.1, Eq. 8) with actuator limits.

    ẋ = v cos φ,   ẏ = v sin φ,   φ̇ = v tan δ / L                                   (Eq. 8)

The state is ``(x, y, φ, v, δ)``. A command ``(v_cmd, δ_cmd)`` is tracked within one step at
most at the acceleration limit and the steering-rate limit, and clipped to the speed and
steering-angle limits; the pose is then integrated with the midpoint heading. The env integrates
the ego car with :func:`step_state` and the DWA predicts with :func:`rollout`, which calls the same
compiled function, so the expert's predictions match the simulation exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from planners.geometry import box_corners, wrap_angle

#: index of each state component
X, Y, PHI, V, DELTA = range(5)


@dataclass(frozen=True)
class VehicleParams:
    """Geometry and limits of the car (SI units; angles in radians)."""

    wheelbase: float = 0.5
    length: float = 0.7
    width: float = 0.4
    max_speed: float = 1.0
    min_speed: float = 0.0
    max_accel: float = 1.0
    max_steer: float = 0.6
    max_steer_rate: float = 1.5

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
