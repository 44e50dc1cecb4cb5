"""Gap acceptance (ours; the paper waits reactively): a stop line before the stretch of path that a
mover will occupy while the car would be there.

Before the car enters a stretch of the path that a mover will occupy while the car would be there
(constant-velocity prediction over ``conflict_horizon`` s — longer than the DWA's horizon), it gets
a stop line in front of that stretch and waits: the stop-and-wait of the paper's oncoming-car
scenario, and waiting for a gap when crossing traffic. The DWA rejects every rollout whose braking
tail crosses the line. While a stop line stands, the path is replanned at most every
``conflict_replan_interval`` s around the movers' predicted sweeps. Movers that yield to the car
are left to the DWA's prediction (:mod:`planners.prediction`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from planners.fusion.config import FusionConfig
from planners.fusion.global_path import GlobalPath
from planners.fusion.masks import sweep_mask
from planners.obstacles import MovingObstacles
from planners.prediction import disc_layout, mover_discs
from planners.vehicle import VehicleParams


@njit(cache=True)
def conflict_zone(pts: np.ndarray, pos: np.ndarray, vel: np.ndarray, reach: np.ndarray, horizon: float,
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


def time_to(ds: np.ndarray, v0: float, v_cruise: float, accel: float) -> np.ndarray:
    """Time for a car to cover ``ds`` m from speed ``v0``, accelerating at ``accel`` to ``v_cruise``
    (0 for ``ds <= 0``)."""
    a = accel
    v0 = min(max(v0, 0.0), v_cruise)
    d_acc = (v_cruise ** 2 - v0 ** 2) / (2 * a)
    ds = np.maximum(ds, 0.0)
    t_acc = (-v0 + np.sqrt(v0 ** 2 + 2 * a * np.minimum(ds, d_acc))) / a
    return t_acc + np.maximum(ds - d_acc, 0.0) / v_cruise


class GapAcceptance:
    """The stop line of the path ahead (``stop_line``: arc length, or ``None``) and the detours
    round the movers' sweeps while it stands."""

    def __init__(self, path: GlobalPath, vehicle: VehicleParams, config: FusionConfig, dt: float) -> None:
        self.path = path
        self.vehicle = vehicle
        self.config = config
        self.dt = dt
        self.stop_line: float | None = None
        self._since_plan = np.inf

    def reset(self) -> None:
        self.stop_line = None
        self._since_plan = np.inf

    def step(self, state: np.ndarray, movers: MovingObstacles | None) -> tuple[float | None, bool]:
        """The stop line for this control step (``None``: the way is clear, or the check is off)
        and whether the path was replanned round the movers' predicted sweeps (the car tracked on
        it)."""
        cfg, path = self.config, self.path
        stop = self.conflict_stop(state, movers) if cfg.conflict_check else None
        self._since_plan += self.dt
        rerouted = False
        if stop is not None and self._since_plan >= cfg.conflict_replan_interval:
            # the path ahead is contested: look for a way around the movers' predicted sweeps
            self._since_plan = 0.0
            new = path.detour(state, self.sweeps(state, movers))
            if new is not None:
                path.adopt(new, state[:2])
                rerouted = True
                stop = self.conflict_stop(state, movers)
        self.stop_line = stop
        return stop, rerouted

    def prefer_clear_start(self, state: np.ndarray, movers: MovingObstacles | None) -> None:
        """At the start of an episode: take a path that keeps out of the movers' predicted sweeps
        when an acceptable one exists (not counted as a replan)."""
        if movers is None or not self.config.conflict_check or not len(movers):
            return
        new = self.path.detour(state, self.sweeps(state, movers))
        if new is not None:
            self.path.set_reference(new)

    def sweeps(self, state: np.ndarray, movers: MovingObstacles | None) -> np.ndarray | None:
        """The cells of the movers' constant-velocity sweeps over ``sweep_horizon`` s."""
        cfg = self.config
        return sweep_mask(self.path.grid, state, movers, 0.5 * self.vehicle.width, cfg.conflict_lateral,
                          cfg.sweep_horizon)

    def conflict_stop(self, state: np.ndarray, movers: MovingObstacles | None) -> float | None:
        """Arc length of the stop line before the first path point a mover will occupy when the
        car would be there (see :class:`planners.fusion.FusionConfig`), or ``None``."""
        cfg, veh = self.config, self.vehicle
        pos, vel, rad = mover_discs(movers)
        if len(pos) and movers.yields.any():
            # a mover that yields stops for the car in its way: no gap to wait for
            keep = ~movers.yields[disc_layout(movers)[0]]
            pos, vel, rad = pos[keep], vel[keep], rad[keep]
        if len(pos) == 0:
            return None
        ref = self.path.reference
        s0 = self.path.progress
        s_end = min(s0 + cfg.conflict_distance, ref.length)
        if s_end <= s0:
            return None
        s_q = np.arange(s0, s_end, 0.25)
        pts = ref.points_at(s_q)
        half_len, half_w = 0.5 * veh.length, 0.5 * veh.width
        # when the car would be at each point (its front entering, its rear leaving)
        v0 = float(state[3])
        vmax = veh.max_speed
        ds = s_q - s0
        e_in = time_to(ds - half_len - cfg.stop_buffer, v0, vmax, veh.max_accel) - cfg.conflict_time_buffer
        e_out = (time_to(ds + half_len + cfg.stop_buffer, v0, 0.7 * vmax, veh.max_accel)
                 + cfg.conflict_time_buffer)
        j = conflict_zone(pts, pos, vel, rad + half_w + cfg.conflict_lateral, cfg.conflict_horizon,
                          e_in, e_out)
        if j < 0:
            return None
        s_stop = float(s_q[j]) - half_len - cfg.stop_buffer
        braking = v0 * v0 / (2.0 * veh.max_accel)
        if s_stop - s0 < braking + 0.05:
            return None          # committed: cannot stop before the conflict any more
        return s_stop
