"""What the road scenarios (Oncoming, Crossing) share: metres to cells, the lane checks, and the
flow lanes of cars filled at random gaps."""

from __future__ import annotations

import numpy as np

from bjadwa_env.core.traffic import BOX, Lanes, Traffic


def cells(metres: float, res: float) -> int:
    """``metres`` in cells of ``res`` metres (at least one)."""
    return max(1, int(round(metres / res)))


def lane_cells(cfg) -> int:
    """Cells across one lane (``cfg.lane_width``), once a car fits in it (``car_width``) and it
    spans two cells; else a ``ValueError`` naming the key."""
    res = cfg.resolution
    lane = cells(cfg.lane_width, res)
    if cfg.car_width > cfg.lane_width:
        raise ValueError(f"config key 'car_width': {cfg.car_width} m is wider than a lane "
                         f"('lane_width' {cfg.lane_width} m)")
    if lane < 2:
        raise ValueError(f"config key 'lane_width': {cfg.lane_width} m is under two cells of "
                         f"{res} m; raise it or lower 'resolution'")
    return lane


def car_traffic(lanes: Lanes, lane_of: np.ndarray, cfg) -> Traffic:
    """A pool of cars (boxes of ``cfg.car_length`` x ``cfg.car_width``), mover ``i`` on lane
    ``lane_of[i]``, driven as ``cfg.traffic`` says."""
    hl, hw = 0.5 * cfg.car_length, 0.5 * cfg.car_width
    m = len(lane_of)
    return Traffic(lanes, lane_of, np.full(m, BOX), np.tile([hl, hw], (m, 1)), cfg.traffic)


def fill_lane(traffic: Traffic, rng: np.random.Generator, lane: int, movers: range,
              gap: tuple[float, float], speed: tuple[float, float], car_length: float) -> None:
    """Place the ``movers`` on flow lane ``lane`` from its start: the first at an arc length drawn
    in ``[0, gap[1]]``, each next one a car length plus a gap drawn in ``gap`` further on, each at a
    speed drawn in ``speed`` (also its desired speed), until the lane or the movers run out."""
    s = rng.uniform(0.0, gap[1])
    for i in movers:
        if s >= traffic.lanes.length[lane]:
            break
        v = rng.uniform(*speed)
        traffic.place(i, s, v, v)
        s += rng.uniform(*gap) + car_length
