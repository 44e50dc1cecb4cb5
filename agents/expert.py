"""Planner policies for the bjadwa env: ``ExpertPolicy`` (BJA* + post-processing + improved DWA, the
paper's planner) and ``ClassicPolicy`` (A* + classic DWA, the "A* + DWA" baseline the paper compares
with). They differ only where the paper names a difference; docs/comparison.md lists every part.

Both have stable-baselines3's ``predict(obs, state=None, episode_start=None, deterministic=True)
-> (action, state)`` and act in the env's own action space (``env.unwrapped.command_to_action``).

**Privileged state.** They do not read ``obs``: each step they read the simulator's ground truth
through ``env.unwrapped`` — ``grid`` (the map), ``ego_state``, ``movers`` (positions, velocities and
footprints of the moving obstacles, which the improved DWA predicts at constant velocity),
``goal``, ``vehicle``, ``dt`` and ``config.goal_tolerance``. This is the usual setting of an expert
for imitation learning and of a planning baseline; an RL agent sees only the observation.

They work with a single env or a vector env whose sub-envs are reachable (Gymnasium's
``SyncVectorEnv`` from ``gym.make_vec(..., vectorization_mode="sync")``, stable-baselines3's
``DummyVecEnv``): one planner per sub-env, batched ``obs`` in, batched actions out. An
``AsyncVectorEnv`` (or ``SubprocVecEnv``) keeps its sub-envs in other processes; make one policy
per sub-env there instead.

A new episode is detected from ``episode_start``, or — when it is not given — from a new grid or
goal or the ego jumping further than it can drive in one step, and the planner is reset (global
plan from the ego's pose to the goal).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from planners.dwa import ClassicDWA, ClassicDWAConfig, ImprovedDWA, ImprovedDWAConfig
from planners.fusion import CLASSIC_FUSION, BJADWAPlanner, FusionConfig, FusionStep


def sub_envs(env: Any) -> list[Any]:
    """The unwrapped single envs behind ``env`` (one env, a Gymnasium sync vector env, or an SB3
    ``DummyVecEnv``); ``ValueError`` when they live in other processes."""
    envs = getattr(env, "envs", None)
    if envs is not None:
        return [e.unwrapped for e in envs]
    if hasattr(env, "num_envs"):
        raise ValueError(
            f"{type(env).__name__} keeps its sub-envs in other processes, so a planner policy cannot "
            "read their state; use gym.make_vec(..., vectorization_mode='sync') / DummyVecEnv, or "
            "make one policy per sub-env")
    u = getattr(env, "unwrapped", env)
    missing = [a for a in ("grid", "ego_state", "movers", "goal", "vehicle", "dt", "command_to_action")
               if not (hasattr(type(u), a) or hasattr(u, a))]
    if missing:
        raise ValueError(f"{type(u).__name__} is not a bjadwa env: it lacks {', '.join(missing)}")
    return [u]


class PlannerPolicy:
    """A :class:`planners.fusion.BJADWAPlanner` driving each (sub-)env of ``env`` from its
    privileged state (see the module docstring). Subclasses choose the planner."""

    def __init__(self, env: Any, show_rollouts: bool = False) -> None:
        self.env = env
        self.envs = sub_envs(env)
        self.vectorised = hasattr(env, "envs")
        self.show_rollouts = bool(show_rollouts)
        n = len(self.envs)
        self._planners: list[BJADWAPlanner | None] = [None] * n
        self._keys: list[tuple | None] = [None] * n
        self._last_xy: list[np.ndarray | None] = [None] * n
        self.last_steps: list[FusionStep | None] = [None] * n
        #: milliseconds spent in the planner by the last ``predict`` call, per sub-env
        self.last_plan_ms = np.zeros(n)

    # ------------------------------------------------------------------ to override
    def make_planner(self, u: Any) -> BJADWAPlanner:
        raise NotImplementedError

    def planner_path(self, i: int = 0) -> np.ndarray | None:
        """The reference path the planner of sub-env ``i`` follows (a fresh array), or None before
        it has planned."""
        planner = self._planners[i]
        return None if planner is None else planner.reference_path.copy()

    # ------------------------------------------------------------------ SB3 interface
    def reset(self) -> None:
        """Forget every episode (the next ``predict`` replans)."""
        self._keys = [None] * len(self.envs)

    def _new_episode(self, i: int, u: Any, state: np.ndarray, goal: np.ndarray) -> bool:
        key = (id(u.grid), float(goal[0]), float(goal[1]))
        last = self._last_xy[i]
        jump = last is not None and float(np.hypot(*(state[:2] - last))) > (
            3.0 * u.vehicle.max_speed * u.dt + 0.1)
        fresh = self._keys[i] != key or jump
        self._keys[i] = key
        return fresh

    def act(self, i: int) -> Any:
        """The action for sub-env ``i`` now."""
        u = self.envs[i]
        t0 = time.perf_counter()
        state = u.ego_state
        goal = u.goal
        planner = self._planners[i]
        if planner is None or planner.grid is not u.grid:
            planner = self._planners[i] = self.make_planner(u)
            self._keys[i] = None
        movers = u.movers
        if self._new_episode(i, u, state, goal) or len(planner.reference_path) == 0:
            planner.reset(state, goal, movers=movers)
        step = planner.step(state, movers)
        self._last_xy[i] = state[:2].copy()
        self.last_steps[i] = step
        if self.show_rollouts and step.dwa is not None and hasattr(u, "set_debug_rollouts"):
            r = step.dwa
            keep = np.flatnonzero(r.admissible[:-1])[::4]
            u.set_debug_rollouts(r.trajectories[keep] if len(keep) else None)
        action = u.command_to_action(*step.command)    # the env's own action type (Box or Discrete)
        self.last_plan_ms[i] = (time.perf_counter() - t0) * 1e3
        return action

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """stable-baselines3's signature: ``(action, state)``; ``observation`` is not read (the
        planner uses privileged state), ``episode_start`` (bool per sub-env) forces a replan."""
        n = len(self.envs)
        if episode_start is not None:
            starts = np.asarray(episode_start, dtype=bool).reshape(-1)
            if starts.size not in (1, n):
                raise ValueError(f"episode_start has {starts.size} entries for {n} envs")
            for i in np.flatnonzero(np.broadcast_to(starts, (n,))):
                self._keys[i] = None
        actions = [self.act(i) for i in range(n)]
        return (np.stack(actions) if self.vectorised else actions[0]), state

    def __call__(self, observation: Any) -> np.ndarray:
        return self.predict(observation)[0]


def _fusion_config(u: Any, **overrides: Any) -> FusionConfig:
    tol = float(getattr(getattr(u, "config", None), "goal_tolerance", 0.5))
    infl = getattr(getattr(u, "config", None), "plan_inflation", None)
    kw: dict[str, Any] = {"goal_tolerance": 0.9 * tol, "plan_inflation": infl}
    kw.update(overrides)
    return FusionConfig(**kw)


#: Per-scenario adjustments of the expert's defaults (the paper notes DWA's strong dependence on
#: parameter tuning, §1; these were chosen with ``benchmarks/evaluation.py``, whose measurements are
#: in docs/comparison.md): ``"dwa"`` keys go to :class:`ImprovedDWAConfig`, ``"fusion"`` keys to
#: :class:`FusionConfig`.
#:
#: * Crossing: traffic streams past both sides of a waiting car, where "never rest in a mover's way"
#:   only leaves it stranded mid-road, so the rest check is off.
#: * Oncoming: the oncoming cars do not yield and pass 0.1 m from a car beside a parked obstacle,
#:   so the car must see a whole gap before it commits: gap acceptance over 14 s / 14 m, and
#:   detours planned around the cars' sweeps over 30 s (which keeps it in its own lane between
#:   the parked obstacles); no elastic band (it would push the path off the parked obstacles into
#:   the oncoming lane).
#: * Mixed: the elastic band keeps the path 1.5 m (not 1 m) clear where Map 4 allows, so the car
#:   swings wide enough into its right-angle turns; no rest check (its discs yield: the DWA predicts
#:   them to stop before the car, and standing where one will pass is safe).
EXPERT_PRESETS: dict[str, dict[str, dict[str, Any]]] = {
    "MixedEnv": {"fusion": {"relax_clearance": 1.5}, "dwa": {"rest_horizon": 0.0}},
    "CrossingEnv": {"dwa": {"rest_horizon": 0.0}},
    "OncomingEnv": {"fusion": {"sweep_horizon": 30.0, "conflict_horizon": 14.0, "conflict_distance": 14.0,
                               "relax_clearance": 0.0}},
}


class ExpertPolicy(PlannerPolicy):
    """BJA* + post-processing + the improved DWA (paper §2.3) on ``env.unwrapped``'s privileged
    state; see :mod:`agents.expert`. ``dwa_config`` / ``fusion`` override the defaults and the
    scenario's entry of :data:`EXPERT_PRESETS`; ``dwa`` (keys of :class:`ImprovedDWAConfig`) is
    merged over the preset's, where ``dwa_config`` replaces it whole."""

    def __init__(self, env: Any, dwa_config: ImprovedDWAConfig | None = None,
                 fusion: dict[str, Any] | None = None, show_rollouts: bool = False,
                 dwa: dict[str, Any] | None = None) -> None:
        self.dwa_config = dwa_config
        self.dwa = dict(dwa or {})
        self.fusion = dict(fusion or {})
        super().__init__(env, show_rollouts)

    def make_planner(self, u: Any) -> BJADWAPlanner:
        preset = EXPERT_PRESETS.get(type(u).__name__, {})
        cfg = self.dwa_config or ImprovedDWAConfig(**{**preset.get("dwa", {}), **self.dwa})
        fusion = {**preset.get("fusion", {}), **self.fusion}
        return BJADWAPlanner(u.grid, u.vehicle, ImprovedDWA(u.vehicle, cfg), _fusion_config(u, **fusion),
                             dt=u.dt)


class ClassicPolicy(PlannerPolicy):
    """The "A* + DWA" baseline of the paper's comparison (§3.2.2, Fig. 19: "the traditional fusion
    algorithm of A* and DWA"): the raw A* path on the 8-neighbourhood (no BJA*, no post-processing,
    no elastic band) tracked by the classic DWA of Fox et al. (1997) — heading, clearance and
    velocity with fixed weights, movers seen where they are now (no prediction, hence no gap
    acceptance). Everything else — planning on the inflated grid, path tracking and the per-rollout
    look-ahead point, the braking-tail admissibility, replanning, stall recovery (reversing where
    the scenario has a reverse gear, driving on out of a stall where it has none), the stuck breaker
    and making room for a yielding mover — is the expert's machinery
    (:data:`planners.fusion.CLASSIC_FUSION`; docs/comparison.md lists every part). ``fusion``
    overrides :class:`FusionConfig` keys, e.g. ``{"relax_clearance": 1.0}`` adds the expert's
    elastic band."""

    def __init__(self, env: Any, dwa_config: ClassicDWAConfig | None = None,
                 fusion: dict[str, Any] | None = None, show_rollouts: bool = False) -> None:
        self.dwa_config = dwa_config or ClassicDWAConfig()
        self.fusion = {**CLASSIC_FUSION, **(fusion or {})}
        super().__init__(env, show_rollouts)

    def make_planner(self, u: Any) -> BJADWAPlanner:
        return BJADWAPlanner(u.grid, u.vehicle, ClassicDWA(u.vehicle, self.dwa_config),
                             _fusion_config(u, **self.fusion), dt=u.dt)


PolicyFactory = Callable[[Any], Any]
