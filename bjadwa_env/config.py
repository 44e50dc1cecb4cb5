"""Validated configuration dataclasses (highway-env style: a nested dict in, typed config out).

Every field carries its bounds and a one-line doc in ``metadata``; :func:`from_dict` merges a
user's (possibly nested) dict into a scenario's defaults and raises ``ValueError`` naming the key
(``"observation.lidar_beams"``) for an unknown key, a wrong type or an out-of-range value. The
dataclasses validate themselves in ``__post_init__`` too, so direct construction is checked.

Units: metres, seconds, radians. The defaults are chosen so that the paper's behaviours happen at
the paper's scale (its car drives at about 0.5 m/s on 20×20 and 30×30 maps): see the docs page
``docs/environment.md`` ("Scale").
"""

from __future__ import annotations

import dataclasses
import math
import typing
from dataclasses import dataclass, field
from typing import Any, TypeVar

import numpy as np

from bjadwa_env.core.reference import SMOOTHING
from planners.api import METHODS
from planners.vehicle import VehicleParams

C = TypeVar("C")


def _f(default: Any, doc: str, lo: float | None = None, hi: float | None = None,
       choices: tuple[Any, ...] | None = None, lo_open: bool = False) -> Any:
    """A dataclass field with its documentation and bounds (``lo_open``: ``value > lo``)."""
    meta = {"doc": doc, "lo": lo, "hi": hi, "choices": choices, "lo_open": lo_open}
    if isinstance(default, (list, dict)):
        return field(default_factory=lambda: type(default)(default), metadata=meta)
    return field(default=default, metadata=meta)


def _sub(factory: Any, doc: str) -> Any:
    return field(default_factory=factory, metadata={"doc": doc})


_NUMBER = (int, float, np.integer, np.floating)


def _check_scalar(name: str, value: Any, tp: Any, meta: dict[str, Any]) -> Any:
    """Type-check and bound-check one value; returns it as the Python type (any numpy scalar of the
    right kind is accepted, ints for floats too; bools are not numbers)."""
    if tp is bool:
        if not isinstance(value, (bool, np.bool_)):
            raise ValueError(f"config key {name!r} must be a bool, got {value!r}")
        return bool(value)
    if tp is int:
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
            raise ValueError(f"config key {name!r} must be an int, got {value!r}")
        value = int(value)
    elif tp is float:
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, _NUMBER):
            raise ValueError(f"config key {name!r} must be a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise ValueError(f"config key {name!r} must be finite, got {value!r}")
    elif tp is str:
        if not isinstance(value, str):
            raise ValueError(f"config key {name!r} must be a string, got {value!r}")
        value = str(value)
    choices = meta.get("choices")
    if choices is not None and value not in choices:
        raise ValueError(f"config key {name!r} must be one of {list(choices)}, got {value!r}")
    lo, hi = meta.get("lo"), meta.get("hi")
    if lo is not None and (value <= lo if meta.get("lo_open") else value < lo):
        op = ">" if meta.get("lo_open") else ">="
        raise ValueError(f"config key {name!r} must be {op} {lo}, got {value!r}")
    if hi is not None and value > hi:
        raise ValueError(f"config key {name!r} must be <= {hi}, got {value!r}")
    return value


def _validate(obj: Any, prefix: str = "") -> None:
    hints = typing.get_type_hints(type(obj))
    for f in dataclasses.fields(obj):
        name = prefix + f.name
        value = getattr(obj, f.name)
        tp = hints[f.name]
        if dataclasses.is_dataclass(tp):
            if not isinstance(value, tp):
                raise ValueError(f"config key {name!r} must be a {tp.__name__} or a dict")
            _validate(value, name + ".")
            continue
        origin = typing.get_origin(tp)
        if origin is tuple:
            # a (low, high) range of floats
            if isinstance(value, np.ndarray) and value.shape == (2,):
                value = tuple(value.tolist())
            if not (isinstance(value, (tuple, list)) and len(value) == 2):
                raise ValueError(f"config key {name!r} must be a (low, high) pair, got {value!r}")
            pair = tuple(_check_scalar(name, v, float, f.metadata) for v in value)
            if pair[0] > pair[1]:
                raise ValueError(f"config key {name!r} must have low <= high, got {value!r}")
            object.__setattr__(obj, f.name, pair)
        else:
            object.__setattr__(obj, f.name, _check_scalar(name, value, tp, f.metadata))
    post = getattr(obj, "_check", None)
    if post is not None:
        post(prefix)


class _Validated:
    """Mixin: validate on construction."""

    def __post_init__(self) -> None:
        _validate(self)


def from_dict(cls: type[C], overrides: dict[str, Any] | None, base: C | None = None,
              prefix: str = "") -> C:
    """``base`` (default ``cls()``) with the keys of the nested dict ``overrides`` replaced.

    Raises ``ValueError`` naming the key for an unknown key or an invalid value.
    """
    base = cls() if base is None else base
    if overrides is None:
        return base
    if dataclasses.is_dataclass(overrides) and isinstance(overrides, cls):
        return overrides
    if not isinstance(overrides, dict):
        raise ValueError(f"config {prefix or cls.__name__!r} must be a dict, got {type(overrides).__name__}")
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    changes: dict[str, Any] = {}
    for key, value in overrides.items():
        if key not in names:
            raise ValueError(
                f"unknown config key {prefix + str(key)!r} for {cls.__name__}; valid keys: {sorted(names)}"
            )
        tp = hints[key]
        if dataclasses.is_dataclass(tp) and isinstance(value, dict):
            value = from_dict(tp, value, getattr(base, key), prefix + key + ".")
        changes[key] = value
    try:
        return dataclasses.replace(base, **changes)
    except ValueError as exc:
        # name nested keys in full ("vehicle.min_speed"), not just the leaf
        msg = str(exc)
        if prefix and msg.startswith("config key '"):
            msg = "config key '" + prefix + msg[len("config key '"):]
        raise ValueError(msg) from None


def describe(cls: type) -> list[tuple[str, Any, str]]:
    """``(key, default, doc)`` rows of a config class, nested keys dotted (the docs' scenario
    pages are generated from it).

    The defaults are read from an instance, so a scenario's own nested defaults (e.g. Mixed's
    ``vehicle.min_speed``) are the ones reported."""
    return _describe(cls())


def _describe(inst: Any) -> list[tuple[str, Any, str]]:
    rows: list[tuple[str, Any, str]] = []
    for f in dataclasses.fields(inst):
        value = getattr(inst, f.name)
        if dataclasses.is_dataclass(value):
            rows += [(f"{f.name}.{k}", d, doc) for k, d, doc in _describe(value)]
        else:
            rows.append((f.name, value, f.metadata.get("doc", "")))
    return rows


def merge_kwargs(cls: type[C], config: dict[str, Any] | C | None, kwargs: dict[str, Any]) -> Any:
    """``config`` with the top-level keyword arguments of ``gym.make(id, movers=3, ...)`` merged in
    (Gymnasium's convention: keywords as config shorthand; nested dicts merge key by key).

    A key given both ways with different values is a ``ValueError`` naming it; unknown keys are
    refused by :func:`from_dict`.
    """
    if not kwargs:
        return config
    if config is None:
        return dict(kwargs)
    if isinstance(config, cls):
        _check_conflicts(dataclasses.asdict(config), kwargs, "")
        return from_dict(cls, kwargs, base=config)
    if not isinstance(config, dict):
        return config               # from_dict names the wrong type
    _check_conflicts(config, kwargs, "")
    return _merge(config, kwargs)


def _check_conflicts(config: dict[str, Any], kwargs: dict[str, Any], prefix: str) -> None:
    for key, value in kwargs.items():
        if key not in config:
            continue
        have = config[key]
        if isinstance(have, dict) and isinstance(value, dict):
            _check_conflicts(have, value, f"{prefix}{key}.")
        elif not _same(have, value):
            raise ValueError(f"config key {prefix + str(key)!r} given twice with different values: "
                             f"{have!r} in config= and {value!r} as a keyword argument")


def _same(a: Any, b: Any) -> bool:
    """Equal values of the same kind (``True`` is not ``1`` here)."""
    if isinstance(a, (tuple, list)) and isinstance(b, (tuple, list)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, (bool, np.bool_)) != isinstance(b, (bool, np.bool_)):
        return False
    try:
        return bool(a == b)
    except (TypeError, ValueError):
        return False


def _merge(a: dict[str, Any], b: dict[str, Any]) -> dict[str, Any]:
    out = dict(a)
    for key, value in b.items():
        nested = isinstance(a.get(key), dict) and isinstance(value, dict)
        out[key] = _merge(a[key], value) if nested else value
    return out


# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class VehicleConfig(_Validated, VehicleParams):
    """The ego car (kinematic bicycle model, paper Eq. 8) and its actuator limits: the fields of
    :class:`planners.vehicle.VehicleParams`, validated as config keys."""

    def _check(self, prefix: str) -> None:
        if self.min_speed >= self.max_speed:
            raise ValueError(f"config key {prefix + 'min_speed'!r} must be < max_speed ({self.max_speed})")

    def params(self) -> VehicleParams:
        """The same values as a plain :class:`planners.vehicle.VehicleParams`."""
        return VehicleParams(**dataclasses.asdict(self))


@dataclass(frozen=True)
class ObservationConfig(_Validated):
    """What the agent sees (see ``bjadwa_env.observation``)."""

    type: str = _f("flat", "'flat' (one float32 Box), 'dict' (adds the K nearest movers) or 'conflict' "
                   "('dict' plus their time to conflict with the ego's heading line)",
                   choices=("flat", "dict", "conflict"))
    lidar_beams: int = _f(32, "number N of lidar rays, evenly spaced over 360 deg from the heading", lo=0,
                          hi=1024)
    lidar_range: float = _f(5.0, "lidar range (m); ranges are divided by it", lo=0.0, lo_open=True, hi=100.0)
    lidar_backend: str = _f("numba", "'numba' (exact ray-grid traversal + analytic movers) or 'pymunk' "
                            "(Space.segment_query_first); they agree to 1e-6 m", choices=("numba", "pymunk"))
    path_points: int = _f(5, "number K of reference-path points ahead, in the ego frame", lo=0, hi=64)
    path_spacing: float = _f(1.0, "arc-length spacing of those points (m)", lo=0.0, lo_open=True, hi=10.0)
    max_tracking_error: float = _f(2.0, "lateral error (m) that maps to +-1", lo=0.0, lo_open=True, hi=100.0)
    movers: int = _f(5, "K nearest movers in the 'dict' observation", lo=0, hi=64)
    mover_range: float = _f(10.0, "relative positions (m) that map to +-1 ('dict')", lo=0.0, lo_open=True,
                            hi=1000.0)
    conflict_horizon: float = _f(10.0, "prediction horizon (s) of the 'conflict' observation's times, which "
                                 "map to [0, 1]", lo=0.0, lo_open=True, hi=1000.0)


@dataclass(frozen=True)
class ActionConfig(_Validated):
    """How actions map onto the (speed, steering) command (see ``bjadwa_env.action``)."""

    type: str = _f("continuous", "'continuous' (Box(-1, 1, (2,)), the default and the DWA's space) or "
                   "'discrete' (a speeds x steers grid of commands)", choices=("continuous", "discrete"))
    speeds: int = _f(3, "'discrete': commanded speeds, evenly from min_speed to max_speed", lo=2, hi=64)
    steers: int = _f(5, "'discrete': steering angles, evenly from -max_steer to max_steer (odd: 0 included)",
                     lo=2, hi=64)


@dataclass(frozen=True)
class RewardConfig(_Validated):
    """Reward weights; each term is reported in ``info["reward_terms"]``."""

    progress: float = _f(1.0, "per metre of new progress along the reference path", lo=0.0, hi=1000.0)
    goal: float = _f(10.0, "bonus on reaching the goal", lo=0.0, hi=1000.0)
    collision: float = _f(-10.0, "terminal penalty on a collision", hi=0.0, lo=-1000.0)
    time: float = _f(-0.01, "per step", hi=0.0, lo=-1000.0)
    comfort_accel: float = _f(-0.05, "times (dv / (max_accel dt))^2 per step", hi=0.0, lo=-1000.0)
    comfort_steer: float = _f(-0.05, "times (d delta / (max_steer_rate dt))^2 per step", hi=0.0, lo=-1000.0)


@dataclass(frozen=True)
class CostConfig(_Validated):
    """The safety cost ``info["cost"]`` (Safety-Gymnasium's convention: a per-step cost beside the
    reward, for constrained RL)."""

    clearance_margin: float = _f(0.0, "also cost 1.0 for each step whose clearance (info['clearance']) is "
                                 "below this margin (m); 0: only collisions cost", lo=0.0, hi=3.0)


@dataclass(frozen=True)
class TrafficConfig(_Validated):
    """Scripted movers: IDM gap keeping (Treiber et al. 2000) along straight lanes."""

    idm_accel: float = _f(1.0, "IDM maximum acceleration a (m/s^2)", lo=0.0, lo_open=True, hi=20.0)
    idm_decel: float = _f(1.5, "IDM comfortable deceleration b (m/s^2)", lo=0.0, lo_open=True, hi=20.0)
    idm_max_brake: float = _f(4.0, "hardest braking a mover applies (m/s^2)", lo=0.0, lo_open=True, hi=50.0)
    idm_headway: float = _f(1.0, "IDM desired time headway T (s)", lo=0.0, hi=10.0)
    idm_min_gap: float = _f(0.4, "IDM jam distance s0 (m)", lo=0.0, hi=10.0)
    yield_to_ego: bool = _f(False, "movers treat the ego as a leader when it is ahead in their path "
                            "(brake for it); when off, the ego must keep clear itself")


@dataclass(frozen=True)
class EnvConfig(_Validated):
    """Keys every scenario shares."""

    dt: float = _f(0.1, "control period (s)", lo=0.0, lo_open=True, hi=1.0)
    physics_substeps: int = _f(1, "pymunk steps per control step, the ego's contacts checked after each (a "
                               "swept test for fast bodies; 1 is exact at the default speeds)", lo=1, hi=50)
    planner: str = _f("astar", "global planner for the reference path (any planners.METHODS name)",
                      choices=tuple(METHODS))
    plan_inflation: float = _f(0.4, "plan on the grid inflated by this radius (m; ~ the car's circumscribing "
                               "radius)", lo=0.0, hi=5.0)
    smooth_path: str = _f("full", "post-process the planned path: 'full' (planners.smoothing: redundant "
                          "nodes removed, cubic Bezier corners within the car's curvature limit), "
                          "'corners' (Bezier corners only) or 'none'", choices=SMOOTHING)
    goal_tolerance: float = _f(0.5, "success when the ego reference point is this close to the goal (m)",
                               lo=0.0, lo_open=True, hi=100.0)
    vehicle: VehicleConfig = _sub(VehicleConfig, "the ego car")
    observation: ObservationConfig = _sub(ObservationConfig, "the observation")
    action: ActionConfig = _sub(ActionConfig, "the action space")
    reward: RewardConfig = _sub(RewardConfig, "the reward weights")
    traffic: TrafficConfig = _sub(TrafficConfig, "the movers' driver model")
    cost: CostConfig = _sub(CostConfig, "the safety cost info['cost']")


@dataclass(frozen=True)
class OncomingConfig(EnvConfig):
    """Oncoming (paper Fig. 16): a two-lane road, parked obstacles in the ego's lane, oncoming cars."""

    smooth_path: str = _f("corners", "post-process the planned path; 'corners' here: the A* path keeps to "
                          "the ego's lane up to each parked obstacle, where line-of-sight shortcuts "
                          "('full') would cut diagonally across the oncoming lane", choices=SMOOTHING)
    resolution: float = _f(0.5, "metres per grid cell", lo=0.05, hi=5.0)
    road_length: float = _f(24.0, "road length (m)", lo=6.0, hi=500.0)
    lane_width: float = _f(1.5, "width of each of the two lanes (m)", lo=0.5, hi=10.0)
    parked_obstacles: int = _f(2, "parked obstacles in the ego's lane", lo=0, hi=20)
    parked_length: tuple[float, float] = _f((1.0, 2.0), "length range of a parked obstacle (m)", lo=0.0,
                                            lo_open=True, hi=20.0)
    oncoming_speed: tuple[float, float] = _f((0.4, 0.7), "desired-speed range of oncoming cars (m/s)",
                                             lo=0.0, lo_open=True, hi=10.0)
    oncoming_gap: tuple[float, float] = _f((6.0, 14.0), "spawn gap range between oncoming cars (m)",
                                           lo=0.5, hi=100.0)
    max_oncoming: int = _f(4, "pool of oncoming cars alive at once", lo=0, hi=64)
    car_length: float = _f(0.7, "length of a mover car (m)", lo=0.0, lo_open=True, hi=10.0)
    car_width: float = _f(0.4, "width of a mover car (m)", lo=0.0, lo_open=True, hi=5.0)


@dataclass(frozen=True)
class CrossingConfig(EnvConfig):
    """Crossing (paper Fig. 17): the ego crosses a two-way main road carrying dense traffic."""

    resolution: float = _f(0.5, "metres per grid cell", lo=0.05, hi=5.0)
    size: float = _f(20.0, "side of the square map (m)", lo=8.0, hi=500.0)
    lane_width: float = _f(1.5, "width of each main-road lane and of the side road (m)", lo=0.5, hi=10.0)
    traffic_speed: tuple[float, float] = _f((0.5, 0.8), "desired-speed range of the cars (m/s)", lo=0.0,
                                            lo_open=True, hi=10.0)
    traffic_gap: tuple[float, float] = _f((2.5, 7.0), "spawn gap range between cars in a lane (m)", lo=0.5,
                                          hi=100.0)
    cars_per_lane: int = _f(8, "pool of cars per lane", lo=0, hi=64)
    car_length: float = _f(0.7, "length of a mover car (m)", lo=0.0, lo_open=True, hi=10.0)
    car_width: float = _f(0.4, "width of a mover car (m)", lo=0.0, lo_open=True, hi=5.0)


@dataclass(frozen=True)
class GridMapConfig(EnvConfig):
    """GridMap: any grid (a built-in name or a Moving AI ``.map`` path) with random start, goal and movers."""

    map: str = _f("map5", "built-in map name ('map4', 'map5', ...) or a path to a Moving AI .map file")
    resolution: float = _f(1.0, "metres per grid cell", lo=0.05, hi=10.0)
    endpoints: str = _f("random", "'random' start/goal, or 'builtin' (the map's S and G marks)",
                        choices=("random", "builtin"))
    min_goal_distance: float = _f(8.0, "random start and goal at least this far apart (m, straight line)",
                                  lo=0.0, hi=10000.0)
    movers: int = _f(10, "number of movers (fewer if the map has no room for more patrol lines: see "
                     "info['n_movers'])", lo=0, hi=256)
    mover_speed: tuple[float, float] = _f((0.2, 0.6), "desired-speed range of the movers (m/s)", lo=0.0,
                                          lo_open=True, hi=10.0)
    mover_radius: float = _f(0.3, "radius of a (disc) mover (m)", lo=0.05, hi=5.0)
    mover_lane_length: tuple[float, float] = _f((3.0, 10.0), "length range of a mover's patrol line (m)",
                                                lo=0.0, lo_open=True, hi=100.0)
    keep_clear: float = _f(1.0, "movers' patrol lines keep this far from the start and goal (m)", lo=0.0,
                           hi=100.0)
    maps: str | tuple[str, ...] = _f("", "map pool, one map drawn per episode from the reset seed: '' "
                                     "(just 'map'), 'train' / 'test' (disjoint sets of generated maps: "
                                     "blocks, rooms, mazes; see bjadwa_env.pools) or a list of Moving AI "
                                     ".map paths")
    pool_size: int = _f(200, "maps in each generated pool ('train', 'test')", lo=1, hi=1_000_000)
    pool_map_size: int = _f(30, "side of a generated pool map (cells)", lo=12, hi=512)
    max_goal_distance: float = _f(0.0, "random start and goal at most this far apart (m, straight line; "
                                  "0: no limit)", lo=0.0, hi=10000.0)
    time_limit_speed: float = _f(0.25, "episode time limit = reference-path length / this nominal speed "
                                 "(m/s), at least min_time_limit (info['time_limit'], s); 0: min_time_limit "
                                 "alone", lo=0.0, hi=50.0)
    min_time_limit: float = _f(100.0, "shortest episode time limit (s)", lo=0.0, lo_open=True, hi=1e6)

    def _check(self, prefix: str) -> None:
        maps = self.maps
        if isinstance(maps, list):
            maps = tuple(maps)
        if isinstance(maps, str):
            if maps not in ("", "train", "test"):
                raise ValueError(f"config key {prefix + 'maps'!r} must be '', 'train', 'test' or a list of "
                                 f"Moving AI .map paths, got {maps!r}")
        elif not (isinstance(maps, tuple) and maps and all(isinstance(m, str) and m for m in maps)):
            raise ValueError(f"config key {prefix + 'maps'!r} must be '', 'train', 'test' or a non-empty "
                             f"list of Moving AI .map paths, got {maps!r}")
        object.__setattr__(self, "maps", maps)
        if 0 < self.max_goal_distance < self.min_goal_distance:
            raise ValueError(f"config key {prefix + 'max_goal_distance'!r} must be 0 or >= min_goal_distance "
                             f"({self.min_goal_distance}), got {self.max_goal_distance}")


@dataclass(frozen=True)
class MixedConfig(GridMapConfig):
    """Mixed (paper Fig. 18): built-in Map 4 (20x20) with static blocks and 10 movers of random heading
    and speed, start and goal at the map's S and G marks; the movers yield to the ego and the ego can
    reverse (see :class:`bjadwa_env.envs.mixed.MixedEnv`)."""

    map: str = _f("map4", "built-in map name ('map4', 'map5', ...) or a path to a Moving AI .map file")
    endpoints: str = _f("builtin", "'random' start/goal, or 'builtin' (the map's S and G marks)",
                        choices=("random", "builtin"))
    time_limit_speed: float = _f(0.0, "unused here: Mixed-v0 episodes end at the registered TimeLimit "
                                 "(1000 steps)", lo=0.0, hi=50.0)
    vehicle: VehicleConfig = _sub(lambda: VehicleConfig(min_speed=-0.3),
                                  "the ego car; here with a reverse gear (min_speed -0.3 m/s) to back out of "
                                  "Map 4's tight corners")
    traffic: TrafficConfig = _sub(lambda: TrafficConfig(yield_to_ego=True),
                                  "the movers' driver model; here the movers yield to the ego (they avoid "
                                  "collisions themselves, like pedestrians or robots)")
