"""Action types (``config["action"]["type"]``). The default (and the DWA's output) is a continuous
``(speed, steering)`` command.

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


class DiscreteAction:
    """``Discrete(speeds · steers)``: action ``k`` commands speed ``k // steers`` of an even grid on
    ``[min_speed, max_speed]`` and steering ``k % steers`` of an even grid on
    ``[-max_steer, max_steer]`` (for value-based agents such as DQN). :meth:`to_action` picks the
    nearest grid command."""

    def __init__(self, vehicle: VehicleConfig, speeds: int, steers: int):
        self.speeds = np.linspace(vehicle.min_speed, vehicle.max_speed, speeds)
        self.steers = np.linspace(-vehicle.max_steer, vehicle.max_steer, steers)
        self.space = spaces.Discrete(speeds * steers)

    def to_command(self, action: int | np.integer | np.ndarray) -> tuple[float, float]:
        """``(v_cmd, δ_cmd)`` of grid action ``action`` (an integer in ``[0, n)``, else ``ValueError``)."""
        a = np.asarray(action)
        k = int(a.reshape(())) if a.size == 1 and np.issubdtype(a.dtype, np.integer) else -1
        if not 0 <= k < self.space.n:
            raise ValueError(f"action must be an integer in [0, {self.space.n}), got {action!r}")
        n = len(self.steers)
        return float(self.speeds[k // n]), float(self.steers[k % n])

    def to_action(self, v: float, delta: float) -> np.int64:
        """The grid action nearest to the command ``(v, δ)``."""
        i = int(np.argmin(np.abs(self.speeds - float(v))))
        j = int(np.argmin(np.abs(self.steers - float(delta))))
        return np.int64(i * len(self.steers) + j)


ACTION_TYPES = {"continuous": ContinuousAction, "discrete": DiscreteAction}


def action_type(cfg, vehicle: VehicleConfig) -> ContinuousAction | DiscreteAction:
    """The action type named by the ``action`` config."""
    if cfg.type == "discrete":
        return DiscreteAction(vehicle, cfg.speeds, cfg.steers)
    return ContinuousAction(vehicle)
