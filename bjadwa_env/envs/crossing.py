"""``bjadwa/Crossing-v0``: paper Fig. 17 — the ego crosses a two-way main road with dense traffic."""

from __future__ import annotations

import numpy as np

from bjadwa_env.config import CrossingConfig
from bjadwa_env.core.traffic import FLOW, Lanes
from bjadwa_env.envs.base import BjadwaEnv, Layout
from bjadwa_env.envs.roads import car_traffic, cells, fill_lane, lane_cells
from planners.grid import GridMap


class CrossingEnv(BjadwaEnv):
    """
    ## Description

    The paper's congested-road crossing (Fig. 17). A square map (``size`` metres a side) is
    blocked except for a horizontal two-lane main road through its middle and a vertical two-lane
    side road. The ego drives up the side road (−y, right-hand lane) across the main road to a
    goal at the top. Each main-road lane carries a dense flow of cars (boxes of ``car_length`` x
    ``car_width``; +x in the lower lane, −x in the upper one) entering at the map edge every
    ``traffic_gap`` metres at speeds in ``traffic_speed``, keeping gaps with IDM and leaving at
    the far edge. They do not yield to the ego (``traffic.yield_to_ego`` is False by default): the
    ego has to find a gap.

    ## Action Space

    The speed and steering commands of the default continuous action (``Box(-1, 1, (2,), float32)``,
    scaled onto the car's speed and steering ranges with its acceleration and steering-rate
    limits; ``env.unwrapped.action_to_command`` gives the command of an action; values out of range
    are clipped, NaN/inf are a ``ValueError``). Crossing the main road is a matter of the speed
    command: when to go, and how fast through the gap.

    ## Observation Space

    By ``config["observation"]["type"]`` (layouts in ``bjadwa_env.observation``): ``"flat"``, 48
    float32 values of the ego's tracking state, the goal, the path ahead and 32 lidar ranges, in
    which the main-road cars show only as lidar returns; ``"dict"``, which adds the nearest cars of
    both lanes with their velocities; and ``"conflict"``, which adds for each of them the time to
    conflict with the ego's heading line (the gap-acceptance cue this scene turns on).

    ## Rewards

    The shared terms, weighted by ``config["reward"]`` and listed per step in
    ``info["reward_terms"]``: progress along the reference path ``Δs⁺``, a goal bonus, a collision
    penalty (a car hit in the crossing ends the episode), a time cost and a comfort cost on speed
    and steering changes.

    ## Starting State

    The ego stands still 1 m above the bottom edge in the side road's right lane, heading −y; the
    goal is 1 m below the top edge in the same lane. Both main-road lanes start filled with cars at
    random gaps and speeds drawn from ``self.np_random``.

    ## Episode End

    Success once the ego is within ``goal_tolerance`` of the goal at the top
    (``info["is_success"]``); termination on touching the blocked land beside the roads
    (``info["collision"] == "static"``) or a car (``"moving"``; ``info["collision_ego_moving"]``
    says whether the ego was moving); truncation after 600 steps (60 s, the registered
    ``TimeLimit``).

    ## Arguments

    ``config={...}`` with the keys of :class:`bjadwa_env.config.CrossingConfig` (the table below;
    validated, a bad key or value is a ``ValueError`` naming it) and ``render_mode``; keyword
    arguments set top-level keys, e.g. ``gym.make("bjadwa/Crossing-v0", cars_per_lane=4)``.

    ## Version History

    * v0: the paper's Fig. 17 scene.
    """

    config_class = CrossingConfig

    def _map_diagonal(self) -> float:
        cfg = self.config
        res = cfg.resolution
        n = cells(cfg.size, res)
        lane = lane_cells(cfg)
        if 2 * lane + 4 > n:
            raise ValueError(f"config key 'size': {cfg.size} m is too small for two lanes of "
                             f"{cfg.lane_width} m ('lane_width')")
        blocked = np.ones((n, n), dtype=bool)
        lo = n // 2 - lane
        blocked[lo:lo + 2 * lane, :] = False        # main road (rows)
        blocked[:, lo:lo + 2 * lane] = False        # side road (columns)
        self._grid = GridMap(blocked, res, "crossing")
        self._n, self._lo, self._lane = n, lo, lane
        return float(np.hypot(n * res, n * res))

    def _generate(self, rng: np.random.Generator) -> Layout:
        cfg = self.config
        res = cfg.resolution
        n, lo, lane = self._n, self._lo, self._lane
        col = lo + lane + lane // 2                 # centre of the side road's right lane (heading -y)
        start = (col, n - 1 - cells(1.0, res))
        goal = (col, cells(1.0, res))
        hl = 0.5 * cfg.car_length
        size = n * res
        y_upper = (lo + 0.5 * lane) * res           # -x traffic
        y_lower = (lo + 1.5 * lane) * res           # +x traffic
        lanes = Lanes.build([(-hl, y_lower, size + hl, y_lower, FLOW),
                             (size + hl, y_upper, -hl, y_upper, FLOW)])
        k = cfg.cars_per_lane
        traffic = car_traffic(lanes, np.repeat([0, 1], k), cfg)
        for ln in (0, 1):
            fill_lane(traffic, rng, ln, range(ln * k, (ln + 1) * k), cfg.traffic_gap, cfg.traffic_speed,
                      cfg.car_length)
        return Layout(self._grid, start, goal, -0.5 * np.pi, traffic, np.array([cfg.traffic_gap] * 2),
                      np.array([cfg.traffic_speed] * 2))
