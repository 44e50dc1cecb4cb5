"""``bjadwa/Oncoming-v0``: paper Fig. 16 — parked obstacles push the ego into an oncoming lane."""

from __future__ import annotations

import numpy as np

from bjadwa_env.config import OncomingConfig
from bjadwa_env.core.traffic import FLOW, Lanes
from bjadwa_env.envs.base import BjadwaEnv, Layout
from bjadwa_env.envs.roads import car_traffic, cells, fill_lane, lane_cells
from planners.grid import GridMap


class OncomingEnv(BjadwaEnv):
    """
    ## Description

    The paper's car-meeting scene (Fig. 16). A straight two-lane road (``road_length`` x
    2·``lane_width``, kerbs as blocked rows) runs along +x; the ego drives in the lower lane
    (larger y, right-hand traffic on the printed map). ``parked_obstacles`` blocks stand in the
    ego's lane, covering all of it but the cell next to the centre line, so the reference path
    (planned with the car's clearance) swerves into the other lane to pass them, where a stream
    of oncoming cars (boxes of ``car_length`` x ``car_width``, IDM gap keeping, spawned at the
    right edge every ``oncoming_gap`` metres and removed at the left edge) drives towards the ego.
    The ego has to wait for a gap — the stop-and-wait behaviour the paper reports — or pass safely: beside a
    parked obstacle the reference path runs 0.5 m from the oncoming cars' line, so their
    footprints pass 0.1 m apart (the circumscribing discs overlap). Oncoming cars do not brake for
    the ego unless ``traffic.yield_to_ego`` is set (then they do when the ego's rectangle is in
    their path ahead).

    ## Action Space

    ``Box(-1, 1, (2,), float32)``: commanded speed and steering angle, mapped linearly onto
    ``[min_speed, max_speed]`` and ``[-max_steer, max_steer]`` (``env.unwrapped.action_to_command``);
    the acceleration and steering-rate limits apply. Out-of-range values are clipped; NaN/inf raise
    ``ValueError``.

    ## Observation Space

    ``"flat"`` (default): ``Box`` float32 of 48 values — speed, steering, lateral and heading
    error, goal in the ego frame, 5 path points ahead in the ego frame, 32 lidar ranges (layout in
    ``bjadwa_env.observation``); ``"dict"`` adds the nearest movers. ``"conflict"`` adds
    each of those movers' time to conflict with the ego's heading line.

    ## Rewards

    ``progress · Δs⁺ + goal · [reached] + collision · [collided] + time + comfort`` with the
    weights of ``config["reward"]``; every term is in ``info["reward_terms"]``.

    ## Starting State

    The ego stands still 1 m from the left end of its lane, heading +x; the goal is 1 m from the
    right end of the same lane. Parked obstacles (random lengths in ``parked_length``) are placed
    at random at least 5 m from the start end, 4 m from the far end and 2.5 m apart; the
    oncoming lane starts filled with cars at random gaps and speeds. Everything is drawn from
    ``self.np_random``.

    ## Episode End

    Terminated at the goal (``info["is_success"]``) or on a collision (``info["collision"]``:
    ``"static"`` / ``"moving"``, with ``info["collision_ego_moving"]``); truncated by the registered
    ``TimeLimit`` of 1000 steps (100 s).

    ## Arguments

    ``gym.make("bjadwa/Oncoming-v0", render_mode=..., config={...})`` with the keys of
    :class:`bjadwa_env.config.OncomingConfig`; unknown keys or out-of-range values raise
    ``ValueError`` naming the key.

    Top-level keyword arguments are shorthand for config keys (``gym.make(id, parked_obstacles=1,
    observation={"lidar_beams": 16})``); one that contradicts ``config=`` is a ``ValueError``.

    ## Version History

    * v0: initial version.
    """

    config_class = OncomingConfig

    def _map_diagonal(self) -> float:
        cfg = self.config
        res = cfg.resolution
        self._w = cells(cfg.road_length, res)
        self._lane = lane_cells(cfg)
        self._h = 2 * self._lane + 2
        return float(np.hypot(self._w * res, self._h * res))

    def _generate(self, rng: np.random.Generator) -> Layout:
        cfg = self.config
        res = cfg.resolution
        w, h, lane = self._w, self._h, self._lane
        blocked = np.zeros((h, w), dtype=bool)
        blocked[0, :] = True
        blocked[h - 1, :] = True
        ego_row = lane + 1 + lane // 2             # its centre row
        start = (cells(1.0, res), ego_row)
        goal = (w - 1 - cells(1.0, res), ego_row)
        x = cells(5.0, res)            # room to approach (and wait) before the first obstacle
        end_margin = cells(4.0, res)
        for _ in range(cfg.parked_obstacles):
            length = cells(rng.uniform(*cfg.parked_length), res)
            room = (w - end_margin - length) - x
            if room < 0:
                break
            x0 = x + int(rng.integers(0, max(1, room // max(1, cfg.parked_obstacles)) + 1))
            blocked[lane + 2:h - 1, x0:x0 + length] = True   # the ego's lane but its cell by the centre line
            x = x0 + length + cells(2.5, res)
        grid = GridMap(blocked, res, "oncoming-road")
        # the oncoming lane: right edge -> left edge, at the centre of the upper lane
        y = (1 + 0.5 * lane) * res
        hl = 0.5 * cfg.car_length
        lanes = Lanes.build([(w * res + hl, y, -hl, y, FLOW)])
        m = cfg.max_oncoming
        traffic = car_traffic(lanes, np.zeros(m, dtype=np.int64), cfg)
        fill_lane(traffic, rng, 0, range(m), cfg.oncoming_gap, cfg.oncoming_speed, cfg.car_length)
        return Layout(grid, start, goal, 0.0, traffic, np.array([cfg.oncoming_gap]),
                      np.array([cfg.oncoming_speed]))
