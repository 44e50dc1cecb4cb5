"""Moving obstacles as the planners see them: discs with constant-velocity prediction.

The env's ``unwrapped.movers`` returns this type, and the DWA predicts each obstacle at the same
future instants as its own rollouts: ``p(t) = p₀ + v·t`` — except a mover with a known patrol line
(``patrol_ends``), which the DWA predicts to turn back at the line's ends, and a mover that yields to
the ego (``yields``), which it predicts to stop in front of the car when the car stands in its path
(``planners.prediction.predict_discs``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class MovingObstacles:
    """A snapshot of ``M`` moving obstacles (world metres, m/s).

    ``positions`` and ``velocities`` are ``(M, 2)``; ``radii`` ``(M,)`` is each footprint's
    circumscribing radius; ``headings`` ``(M,)`` and ``half_extents`` ``(M, 2)`` (half length, half
    width) describe rectangular footprints where known (zeros otherwise).
    """

    positions: np.ndarray
    velocities: np.ndarray
    radii: np.ndarray
    headings: np.ndarray = field(default=None)  # type: ignore[assignment]
    half_extents: np.ndarray = field(default=None)  # type: ignore[assignment]
    #: ``(M, 4)`` patrol line ``(x0, y0, x1, y1)`` of a mover that drives back and forth between two
    #: points (it turns back at each end); NaN rows (the default) for movers without one
    patrol_ends: np.ndarray = field(default=None)  # type: ignore[assignment]
    #: ``(M,)`` bool: the mover yields to the ego car — it brakes to a stop in front of the car when
    #: the car stands in its path ahead (``traffic.yield_to_ego``); False (the default) for movers
    #: that drive on regardless
    yields: np.ndarray = field(default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        self.positions = np.asarray(self.positions, dtype=np.float64).reshape(-1, 2)
        m = len(self.positions)
        self.velocities = np.asarray(self.velocities, dtype=np.float64).reshape(m, 2)
        self.radii = np.asarray(self.radii, dtype=np.float64).reshape(m)
        self.headings = (np.zeros(m) if self.headings is None
                         else np.asarray(self.headings, dtype=np.float64).reshape(m))
        self.half_extents = (np.zeros((m, 2)) if self.half_extents is None
                             else np.asarray(self.half_extents, dtype=np.float64).reshape(m, 2))
        self.patrol_ends = (np.full((m, 4), np.nan) if self.patrol_ends is None
                            else np.asarray(self.patrol_ends, dtype=np.float64).reshape(m, 4))
        self.yields = (np.zeros(m, dtype=bool) if self.yields is None
                       else np.asarray(self.yields, dtype=bool).reshape(m))
        for name in ("positions", "velocities", "radii"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise ValueError(f"MovingObstacles.{name} must be finite")
        if np.any(self.radii < 0):
            raise ValueError("MovingObstacles.radii must be >= 0")

    def __len__(self) -> int:
        return len(self.positions)

    @classmethod
    def empty(cls) -> MovingObstacles:
        return cls(np.empty((0, 2)), np.empty((0, 2)), np.empty(0))

    def predict(self, times: np.ndarray) -> np.ndarray:
        """Constant-velocity prediction: ``(len(times), M, 2)`` positions at the given times."""
        t = np.asarray(times, dtype=np.float64).reshape(-1, 1, 1)
        return self.positions[None] + self.velocities[None] * t
