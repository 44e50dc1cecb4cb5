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


class MultiDiscreteAction:
    """``MultiDiscrete([speeds, steers])``: action ``(i, j)`` commands speed ``i`` of an even grid
    on ``[min_speed, max_speed]`` and steering ``j`` of an even grid on ``[-max_steer, max_steer]``.

    Not an env action type (the envs stay continuous): it is the action space of a *categorical*
    behaviour clone (``agents.bc.behaviour_clone(..., action_grid=(speeds, steers))``),
    whose speed decision — wait or go — is a choice between bins instead of a regressed mean, and
    whose steering keeps a fine grid. :meth:`to_action` gives the nearest grid command,
    :meth:`labels` does so for a batch of the env's continuous actions, and
    :meth:`continuous_action` maps a grid action back onto the env's ``Box`` action, so such a
    model drives the continuous env (``agents.policies.GridCommandPolicy``).
    """

    def __init__(self, vehicle: VehicleConfig, speeds: int, steers: int):
        for name, n in (("speeds", speeds), ("steers", steers)):
            if not isinstance(n, int | np.integer) or isinstance(n, bool) or not 2 <= n <= 256:
                raise ValueError(f"MultiDiscreteAction: {name} must be an integer in [2, 256], got {n!r}")
        self.speeds = np.linspace(vehicle.min_speed, vehicle.max_speed, int(speeds))
        self.steers = np.linspace(-vehicle.max_steer, vehicle.max_steer, int(steers))
        self.continuous = ContinuousAction(vehicle)
        self.space = spaces.MultiDiscrete([int(speeds), int(steers)])

    def _indices(self, action) -> tuple[int, int]:
        a = np.asarray(action)
        if a.shape != (2,) or not np.issubdtype(a.dtype, np.integer):
            raise ValueError(f"action must be 2 integers (speed bin, steering bin), got {action!r}")
        i, j = int(a[0]), int(a[1])
        if not (0 <= i < len(self.speeds) and 0 <= j < len(self.steers)):
            raise ValueError(f"action {action!r} is outside the grid [0, {len(self.speeds)}) x "
                             f"[0, {len(self.steers)})")
        return i, j

    def to_command(self, action) -> tuple[float, float]:
        """``(v_cmd, δ_cmd)`` of grid action ``(i, j)`` (integers in range, else ``ValueError``)."""
        i, j = self._indices(action)
        return float(self.speeds[i]), float(self.steers[j])

    def to_action(self, v: float, delta: float) -> np.ndarray:
        """The grid action ``[i, j]`` (int64) nearest to the command ``(v, δ)``."""
        return np.array([np.argmin(np.abs(self.speeds - float(v))),
                         np.argmin(np.abs(self.steers - float(delta)))], dtype=np.int64)

    def labels(self, actions: np.ndarray) -> np.ndarray:
        """``[N, 2]`` int64: the grid action nearest to each of the env's continuous actions
        ``[N, 2]`` (clipped to [-1, 1] like the env does; NaN/inf → ``ValueError``)."""
        actions = np.asarray(actions, dtype=np.float64)
        if actions.ndim != 2 or actions.shape[1] != 2 or not np.all(np.isfinite(actions)):
            raise ValueError(f"labels needs finite continuous actions of shape [N, 2], got shape "
                             f"{actions.shape}")
        a = np.clip(actions, -1.0, 1.0)
        c = self.continuous
        v = c.v_lo + 0.5 * (a[:, 0] + 1.0) * (c.v_hi - c.v_lo)
        delta = a[:, 1] * c.d_max
        i = np.argmin(np.abs(v[:, None] - self.speeds[None, :]), axis=1)
        j = np.argmin(np.abs(delta[:, None] - self.steers[None, :]), axis=1)
        return np.stack([i, j], axis=1).astype(np.int64)

    def continuous_action(self, action) -> np.ndarray:
        """The env's continuous ``Box`` action commanding grid action ``(i, j)``."""
        return self.continuous.to_action(*self.to_command(action))

    def continuous_actions(self, actions: np.ndarray) -> np.ndarray:
        """``[N, 2]`` float32: the env's continuous actions of a batch of grid actions ``[N, 2]``
        (indices are taken as given: use :meth:`to_command` to validate one)."""
        idx = np.asarray(actions, dtype=np.int64).reshape(-1, 2)
        c = self.continuous
        a_v = 2.0 * (self.speeds[idx[:, 0]] - c.v_lo) / (c.v_hi - c.v_lo) - 1.0
        a_d = self.steers[idx[:, 1]] / c.d_max
        return np.clip(np.stack([a_v, a_d], axis=1), -1.0, 1.0).astype(np.float32)
