"""Action types. The default (and the DWA's output) is a continuous ``(speed, steering)`` command.

``ContinuousAction``: ``Box(-1, 1, (2,), float32)``; ``a = (a_v, a_δ)`` maps linearly onto the
commanded speed and steering angle

    v_cmd = min_speed + (a_v + 1) / 2 · (max_speed − min_speed)
    δ_cmd = a_δ · max_steer

and :meth:`ContinuousAction.command_to_action` is its exact inverse. Components outside [-1, 1]
are clipped to it (documented behaviour; the vehicle model then applies its acceleration and
steering-rate limits). NaN or infinite components raise ``ValueError``.
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces

from bjadwa_env.config import VehicleConfig


class ContinuousAction:
    """Commanded speed and steering angle, normalised to ``[-1, 1]^2``."""

    def __init__(self, vehicle: VehicleConfig):
        self.v_lo = float(vehicle.min_speed)
        self.v_hi = float(vehicle.max_speed)
        self.d_max = float(vehicle.max_steer)
        self.space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)

    def to_command(self, action: np.ndarray) -> tuple[float, float]:
        """``(v_cmd, δ_cmd)`` for an action (clipped to [-1, 1]; NaN/inf → ``ValueError``)."""
        try:
            a_v, a_d = (float(x) for x in np.asarray(action, dtype=np.float64).reshape(2))
        except (TypeError, ValueError) as exc:
            raise ValueError(f"action must be 2 numbers (speed, steering), got {action!r}") from exc
        if not (math.isfinite(a_v) and math.isfinite(a_d)):
            raise ValueError(f"action must be finite, got {action!r}")
        a_v = -1.0 if a_v < -1.0 else (1.0 if a_v > 1.0 else a_v)
        a_d = -1.0 if a_d < -1.0 else (1.0 if a_d > 1.0 else a_d)
        return self.v_lo + 0.5 * (a_v + 1.0) * (self.v_hi - self.v_lo), a_d * self.d_max

    def to_action(self, v: float, delta: float) -> np.ndarray:
        """The action whose command is ``(v, δ)`` (clipped into the box)."""
        a_v = 2.0 * (float(v) - self.v_lo) / (self.v_hi - self.v_lo) - 1.0
        a_d = float(delta) / self.d_max
        return np.clip(np.array([a_v, a_d], dtype=np.float32), -1.0, 1.0)


ACTION_TYPES = {"continuous": ContinuousAction}
