"""``EnvView``: what the observation types (and other readers) may see of an env at one step,
read-only — the public interface they read instead of the env's private fields."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from bjadwa_env.core.traffic import Traffic
from planners.grid import GridMap


def read_only(a: np.ndarray) -> np.ndarray:
    """A view of ``a`` that cannot be written through (no copy)."""
    v = a.view()
    v.flags.writeable = False
    return v


class EnvView(NamedTuple):
    """One step of a bjadwa env as its readers see it (``BjadwaEnv.view``; immutable). The arrays
    are read-only views of the env's own (valid until its next ``step``/``reset``; copy to keep).

    Attributes:
        ego_state: ``(5,)`` float64 ``(x, y, heading, speed, steering)`` (``planners.vehicle`` layout).
        goal: ``(2,)`` the goal point (m).
        reference_path: ``(N, 2)`` the planned global path (m).
        path_arc_lengths: ``(N,)`` cumulative arc length along ``reference_path`` (m; first 0).
        arc_length: arc length ``s`` of the ego's projection onto the path (m).
        lateral_error: signed distance of the ego from the path at ``s`` (m).
        path_heading: heading of the path's tangent at ``s`` (rad).
        lidar: ``(beams,)`` lidar ranges (m), ray ``k`` at heading + 2πk/beams.
        traffic: the movers (``pos``, ``vel``, ``active``, ``radii()``; read, do not change).
        grid: the episode's occupancy grid.
    """

    ego_state: np.ndarray
    goal: np.ndarray
    reference_path: np.ndarray
    path_arc_lengths: np.ndarray
    arc_length: float
    lateral_error: float
    path_heading: float
    lidar: np.ndarray
    traffic: Traffic
    grid: GridMap
