"""Mover prediction: where the moving obstacles will be at the DWA's future instants.

The DWA checks each rollout against the movers **predicted at the same future instant** ``t``
(paper §2.2.3, with constant velocity ``p(t) = p₀ + v·t``). Each mover is covered by discs along
its footprint (:func:`mover_discs`), and the prediction goes beyond constant velocity where the
snapshot says more (the paper's named future work):

* a mover with a known patrol line (``MovingObstacles.patrol_ends``) turns back at the line's
  ends (:func:`predict_discs`);
* a mover that yields to the car (``MovingObstacles.yields``) and has it in its way
  (:func:`yielding_in_way`, the env's rule mirrored) is predicted to stand still ``yield_gap`` m
  before it (:func:`yield_stop_times`).

:func:`forecast` puts these together into the :class:`MoverForecast` the DWA's compiled kernel
reads.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from planners.obstacles import MovingObstacles


def mover_discs(movers: MovingObstacles | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cover each mover by discs: ``(positions (K, 2), velocities (K, 2), radii (K,))``.

    A mover with a rectangular footprint (``half_extents`` > 0) gets ``ceil(1.5·hl / hw)`` (≤ 4) discs along
    its heading, each of radius ``hypot(hl / k, hw)``; otherwise one disc of its radius.
    """
    if movers is None or len(movers) == 0:
        return np.empty((0, 2)), np.empty((0, 2)), np.empty(0)
    if (_DISC_CACHE and _DISC_CACHE[0] is movers and np.array_equal(_DISC_CACHE[1], movers.positions)
            and np.array_equal(_DISC_CACHE[2], movers.velocities)):
        return _DISC_CACHE[3]            # the same, unchanged snapshot again in this control step
    out = _mover_discs(movers)
    _DISC_CACHE[:] = [movers, movers.positions.copy(), movers.velocities.copy(), out]
    return out


#: the last snapshot covered by :func:`mover_discs`, its positions/velocities, and its discs
_DISC_CACHE: list = []


def disc_layout(movers: MovingObstacles) -> tuple[np.ndarray, np.ndarray]:
    """The mover index of each disc of :func:`mover_discs` and its offset along the mover's heading."""
    hl = movers.half_extents[:, 0]
    hw = movers.half_extents[:, 1]
    rect = (hl > 0) & (hw > 0)
    if not rect.any():
        return np.arange(len(movers)), np.zeros(len(movers))
    counts = np.where(rect, np.ceil(np.where(rect, 1.5 * hl / np.maximum(hw, 1e-9), 1.0)), 1).astype(np.int64)
    counts = np.minimum(counts, 4)
    idx = np.repeat(np.arange(len(movers)), counts)
    j = np.concatenate([np.arange(c) for c in counts])
    k = counts[idx].astype(np.float64)
    seg = np.where(rect[idx], hl[idx] / k, 0.0)
    return idx, np.where(rect[idx], -hl[idx] + seg * (2 * j + 1), 0.0)


def yielding_in_way(movers: MovingObstacles, ego: np.ndarray,
                    ego_half: tuple[float, float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The env's yielding rule, mirrored: ``(in_way (M,) bool, along (M,) m, end_ahead (M, 2))``.

    A mover that yields (``movers.yields``) brakes for the car when the car's rectangle (``ego``
    state, half length and width ``ego_half``) projected on the mover's heading lies ahead of it and
    overlaps its path laterally; ``along`` is the free distance to that projection and ``end_ahead``
    the end of its patrol line it is heading to (NaN without a line).
    """
    speed = np.hypot(*movers.velocities.T)
    vx, vy = movers.velocities.T
    head = np.where(speed > 1e-9, np.arctan2(vy, vx), movers.headings)
    h = np.stack([np.cos(head), np.sin(head)], axis=1)
    rel = np.asarray(ego[:2], dtype=np.float64) - movers.positions
    along = np.sum(rel * h, axis=1)
    lateral = np.abs(h[:, 0] * rel[:, 1] - h[:, 1] * rel[:, 0])
    c = np.abs(np.cos(ego[2] - head))
    sn = np.abs(np.sin(ego[2] - head))
    e_lon = ego_half[0] * c + ego_half[1] * sn
    e_lat = ego_half[0] * sn + ego_half[1] * c
    rect = (movers.half_extents[:, 0] > 0) & (movers.half_extents[:, 1] > 0)
    hl = np.where(rect, movers.half_extents[:, 0], movers.radii)
    hw = np.where(rect, movers.half_extents[:, 1], movers.radii)
    in_way = movers.yields & (along > 0.0) & (lateral < hw + e_lat)
    ends = movers.patrol_ends
    a, b = ends[:, 0:2], ends[:, 2:4]
    end_ahead = np.where((np.sum((b - a) * h, axis=1) >= 0.0)[:, None], b, a)
    return in_way, along - hl - e_lon, end_ahead


def yield_stop_times(movers: MovingObstacles | None, ego: np.ndarray | None,
                     ego_half: tuple[float, float], gap: float) -> np.ndarray:
    """When each mover that yields to the car is predicted to stand still: ``(M,)`` seconds, ``inf``
    for movers that do not yield, stand already or have the car out of their way
    (:func:`yielding_in_way`); it stops ``gap`` m before the car. A patrolling mover that reaches its
    line's end first turns back instead (and is not stopped).
    """
    if movers is None or len(movers) == 0 or ego is None or not movers.yields.any():
        return np.full(0 if movers is None else len(movers), np.inf)
    in_way, free, end_ahead = yielding_in_way(movers, ego, ego_half)
    speed = np.hypot(*movers.velocities.T)
    in_way &= speed > 1e-9
    travel = np.maximum(free - gap, 0.0)                          # to where it stands still
    patrol = np.all(np.isfinite(movers.patrol_ends), axis=1)
    if patrol.any():                                              # a line's end comes first: it turns
        vel = movers.velocities / np.maximum(speed, 1e-9)[:, None]
        to_end = np.sum((end_ahead - movers.positions) * vel, axis=1)
        in_way &= ~(patrol & (to_end < travel))
    return np.where(in_way, travel / np.maximum(speed, 1e-9), np.inf)


def predict_discs(movers: MovingObstacles | None, pos: np.ndarray, vel: np.ndarray,
                  times: np.ndarray, stop_times: np.ndarray | None = None) -> np.ndarray:
    """Predicted positions ``(len(times), K, 2)`` of the discs ``pos``/``vel`` of :func:`mover_discs`.

    Constant velocity, except that a mover with a known patrol line (``movers.patrol_ends``) turns
    back at the line's ends: its centre's arc length along the line is folded into ``[0, L]`` (a
    reflection, period ``2L``) and its discs follow the reversed heading; and a mover with a finite
    ``stop_times`` entry (``(M,)`` s, from :func:`yield_stop_times`: it yields to the car) stands
    still from then on.
    """
    t = np.asarray(times, dtype=np.float64).reshape(-1, 1, 1)
    if movers is None or len(movers) == 0 or len(pos) == 0:
        return pos[None] + vel[None] * t
    idx, off = disc_layout(movers)
    if stop_times is not None and np.isfinite(stop_times).any():
        t = np.minimum(t, np.asarray(stop_times, dtype=np.float64)[idx][None, :, None])    # (T, K, 1)
    pred = pos[None] + vel[None] * t
    ends = movers.patrol_ends
    patrol = np.all(np.isfinite(ends), axis=1)[idx]
    if not patrol.any():
        return pred
    tp = np.broadcast_to(t, (t.shape[0], len(pos), 1))[:, patrol, 0]                        # (T, P)
    e = ends[idx[patrol]]
    a, b = e[:, 0:2], e[:, 2:4]
    length = np.hypot(*(b - a).T)
    ok = length > 1e-9
    u = (b - a) / np.maximum(length, 1e-9)[:, None]
    head = movers.headings[idx[patrol]]
    h = np.stack([np.cos(head), np.sin(head)], axis=1)
    o = off[patrol]
    centre = pos[patrol] - o[:, None] * h
    rel = centre - a
    s0 = np.sum(rel * u, axis=1)
    lateral = rel - s0[:, None] * u
    vs = np.sum(vel[patrol] * u, axis=1)
    L = np.maximum(length, 1e-9)
    s = np.mod(s0[None] + vs[None] * tp, 2.0 * L[None])       # (T, P)
    back = s > L[None]
    s_f = np.where(back, 2.0 * L[None] - s, s)
    # heading along the line at time t: the current one, reversed after every odd number of turns
    hs = np.sign(np.sum(h * u, axis=1))
    dirn = np.where(vs != 0.0, np.sign(vs), hs)[None] * np.where(back, -1.0, 1.0)
    moving = (vs != 0.0)[None]
    dirn = np.where(moving, dirn, hs[None])
    disc = (a[None] + s_f[..., None] * u[None] + lateral[None]
            + o[None, :, None] * dirn[..., None] * u[None])
    refl = np.where((ok & (vs != 0.0))[None, :, None], disc, pred[:, patrol])
    pred[:, patrol] = refl
    return pred


def _mover_discs(movers: MovingObstacles) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    hl = movers.half_extents[:, 0]
    hw = movers.half_extents[:, 1]
    rect = (hl > 0) & (hw > 0)
    if not rect.any():
        return movers.positions, movers.velocities, movers.radii
    idx, off = disc_layout(movers)
    k = np.bincount(idx, minlength=len(movers))[idx].astype(np.float64)
    seg = np.where(rect[idx], hl[idx] / k, 0.0)
    head = movers.headings[idx]
    pos = movers.positions[idx] + off[:, None] * np.stack([np.cos(head), np.sin(head)], axis=1)
    rad = np.where(rect[idx], np.hypot(seg, hw[idx]), movers.radii[idx])
    return pos, movers.velocities[idx], rad


class MoverForecast(NamedTuple):
    """The movers as the DWA's kernel reads them: ``K`` discs (:func:`mover_discs`).

    ``pos (K, 2)``, ``vel (K, 2)`` (zero when not predicted, or for a disc predicted to stand
    still), ``rad (K,)``; ``pred (T, K, 2)`` the discs at the rollout instants ``times`` (their
    current positions at every instant when not predicted); ``scale (K,)`` multiplies the
    mover margin (0 for a yielding mover that stands with the car in its way: the static margin is
    enough); ``predicted``: whether the movers are predicted at all (the classic DWA sees them
    frozen).
    """

    pos: np.ndarray
    vel: np.ndarray
    rad: np.ndarray
    pred: np.ndarray
    scale: np.ndarray
    predicted: bool


def forecast(movers: MovingObstacles | None, ego: np.ndarray, ego_half: tuple[float, float],
             times: np.ndarray, yield_gap: float, predict: bool) -> MoverForecast:
    """The :class:`MoverForecast` of ``movers`` at ``times`` (s) for the car in state ``ego``
    (half length and width ``ego_half``): constant velocity, patrol lines folded back at their ends,
    yielding movers stopping ``yield_gap`` m before the car (see the module docstring); with
    ``predict=False`` the movers are frozen where they are now."""
    mpos, mvel, mrad = mover_discs(movers)
    if not predict:
        mvel = np.zeros_like(mvel)
    nk = len(times)
    stops = None
    if predict and movers is not None and len(movers) and movers.yields.any():
        stops = yield_stop_times(movers, ego, ego_half, float(yield_gap))
    mpred = np.ascontiguousarray(predict_discs(movers, mpos, mvel, times, stops) if predict
                                 else np.broadcast_to(mpos, (nk,) + mpos.shape))
    mscale = np.ones(len(mpos))
    if stops is not None:
        disc_mover = disc_layout(movers)[0]        # the mover of each disc
        # a yielding mover standing with the car in its way stays put while the car is there:
        # the static safety margin is enough (the mover's own margin would freeze a car that is
        # already inside it — boxed in by discs that wait for it)
        waiting = yielding_in_way(movers, ego, ego_half)[0] & (np.hypot(*movers.velocities.T) < 0.05)
        mscale = np.where(waiting[disc_mover], 0.0, 1.0)
        if np.isfinite(stops).any():
            # the rest check extrapolates from the last predicted instant: a yielding mover
            # stands there
            mvel = np.where(np.isfinite(stops)[disc_mover][:, None], 0.0, mvel)
    return MoverForecast(np.ascontiguousarray(mpos), np.ascontiguousarray(mvel), np.ascontiguousarray(mrad),
                         mpred, mscale, bool(predict))
