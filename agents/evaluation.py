"""Evaluate policies over seeded episodes: ``evaluate`` (one policy) and ``compare`` (several, side by
side), with per-episode rows, aggregates, a printed table, CSV/JSON and the paper's plots.

Episode ``i`` is ``env.reset(seed=seed + i)``, so two policies evaluated with the same ``seed`` meet
the same layouts and traffic, and a run is reproducible bit for bit.

Per episode (one row):

========================  ===========================================================================
``success``               ``info["is_success"]`` at the end
``collision``             ``info["collision"]`` at the end: "none", "static" or "moving"
``at_fault``              a collision while the ego was moving (``info["collision_ego_moving"]``)
``timeout``               truncated by the time limit without success or collision
``time_to_goal``          seconds until success (NaN otherwise)
``distance``              metres driven (sum of the ego's displacements)
``speed_mean/std``        of the ego's speed over the episode (m/s)
``angular_velocity_std``  of the yaw rate ``Δφ/Δt`` (rad/s)
``jerk_rms``              root mean square of ``Δa/Δt``, ``a = Δv/Δt`` (m/s³)
``min_clearance``         ``info["min_clearance"]``: the smallest gap to any obstacle (m)
``plan_ms``               mean wall time of ``policy.predict`` per step (ms)
``return``                sum of rewards
``cost``                  episode cost: sum of ``info["cost"]`` (Safety-Gymnasium's convention: 1 per
                          collision, plus 1 per step below ``config["cost"]["clearance_margin"]``)
========================  ===========================================================================

Aggregates: rates of success / at-fault collision / any collision / timeout, and means over episodes
of the others (``time_to_goal`` over successful episodes; ``min_clearance`` also as the minimum;
``cost`` is the mean episode cost, the quantity a constrained-RL agent keeps below its budget).
"""

from __future__ import annotations

import csv
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from agents.envs import make_env
from agents.policies import policy_label, resolve_policy
from agents.progress import Progress, compile_progress

#: per-episode columns, in table order
COLUMNS = ("seed", "success", "collision", "at_fault", "timeout", "steps", "time_to_goal", "distance",
           "speed_mean", "speed_std", "angular_velocity_std", "jerk_rms", "min_clearance", "plan_ms",
           "return", "cost")
#: aggregate keys, in table order
AGGREGATES = ("episodes", "success_rate", "at_fault_rate", "collision_rate", "timeout_rate",
              "time_to_goal", "distance", "speed_mean", "speed_std", "angular_velocity_std", "jerk_rms",
              "min_clearance", "min_clearance_worst", "plan_ms", "cost")


@dataclass
class Trace:
    """Everything one episode did, for plots: ``times (T+1,)``, ``states (T+1, 5)``, ``actions (T, 2)``,
    the movers' positions per step (list of ``(M_t, 2)``), the env's reference path, the planner's
    reference path (if the policy has one), the grid, the goal."""

    seed: int
    times: np.ndarray
    states: np.ndarray
    actions: np.ndarray
    movers: list[np.ndarray]
    reference_path: np.ndarray
    planner_path: np.ndarray | None
    grid: Any
    goal: np.ndarray


def _write_rows_csv(path: str | Path, env_id: str, rows_by_policy: dict[str, list[dict[str, Any]]]) -> Path:
    """Write per-episode rows as CSV, one line per (policy, episode)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=["policy", "env_id", *COLUMNS])
        writer.writeheader()
        for policy, rows in rows_by_policy.items():
            for row in rows:
                writer.writerow({"policy": policy, "env_id": env_id, **row})
    return path


@dataclass
class EvaluationReport:
    """Rows per episode, aggregates and (for the first few episodes) traces of one policy on one env."""

    policy: str
    env_id: str
    rows: list[dict[str, Any]]
    traces: list[Trace] = field(default_factory=list)
    config: dict[str, Any] | None = None

    def aggregates(self) -> dict[str, float]:
        """The aggregate metrics (see the module docstring)."""
        return aggregate(self.rows)

    def table(self, per_episode: bool = False) -> str:
        """Aligned text: the aggregates (and, with ``per_episode``, every row)."""
        out = format_table({self.policy: self.aggregates()}, title=f"{self.policy} on {self.env_id}")
        if per_episode:
            out += "\n" + format_rows(self.rows)
        return out

    def to_csv(self, path: str | Path) -> Path:
        """Write the per-episode rows as CSV."""
        return _write_rows_csv(path, self.env_id, {self.policy: self.rows})

    def to_dict(self) -> dict[str, Any]:
        return {"policy": self.policy, "env_id": self.env_id, "config": self.config,
                "aggregates": _jsonable(self.aggregates()), "episodes": [_jsonable(r) for r in self.rows]}

    def to_json(self, path: str | Path) -> Path:
        """Write aggregates and rows as JSON."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.to_dict(), indent=2))
        return path

    def plot(self, out_dir: str | Path, episodes: int = 1) -> list[Path]:
        """Save the trajectory and speed/angular-velocity/heading plots (PNG) of the first traces."""
        from agents.plots import plot_profiles, plot_trajectory

        out_dir = Path(out_dir)
        files = []
        for trace in self.traces[:episodes]:
            stem = f"{self.policy}_{_slug(self.env_id)}_seed{trace.seed}"
            files.append(plot_trajectory(trace, out_dir / f"{stem}_trajectory.png",
                                         title=f"{self.policy} — {self.env_id} (seed {trace.seed})"))
            files.append(plot_profiles({self.policy: trace}, out_dir / f"{stem}_profiles.png",
                                       title=f"{self.env_id} (seed {trace.seed})"))
        return files


@dataclass
class Comparison:
    """Several policies evaluated on the same seeded episodes."""

    env_id: str
    reports: dict[str, EvaluationReport]

    def table(self) -> str:
        return format_table({k: r.aggregates() for k, r in self.reports.items()}, title=self.env_id)

    def to_csv(self, path: str | Path) -> Path:
        return _write_rows_csv(path, self.env_id, {k: r.rows for k, r in self.reports.items()})

    def to_json(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps({"env_id": self.env_id,
                                    "policies": {k: r.to_dict() for k, r in self.reports.items()}},
                                   indent=2))
        return path

    def plot(self, out_dir: str | Path) -> list[Path]:
        """Per-policy trajectories and one overlay of the profiles (the paper's Fig. 19 layout)."""
        from agents.plots import plot_profiles

        out_dir = Path(out_dir)
        files: list[Path] = []
        for rep in self.reports.values():
            files.extend(p for p in rep.plot(out_dir) if p.name.endswith("_trajectory.png"))
        traces = {k: r.traces[0] for k, r in self.reports.items() if r.traces}
        if traces:
            seed = next(iter(traces.values())).seed
            files.append(plot_profiles(traces, out_dir / f"compare_{_slug(self.env_id)}_seed{seed}.png",
                                       title=f"{self.env_id} (seed {seed})"))
        return files


# ---------------------------------------------------------------------------------------- metrics
def episode_metrics(states: np.ndarray, dt: float) -> dict[str, float]:
    """Distance, speed mean/std, yaw-rate std and RMS jerk of a state trajectory ``(T+1, 5)``."""
    xy = states[:, :2]
    distance = float(np.hypot(*np.diff(xy, axis=0).T).sum()) if len(states) > 1 else 0.0
    speed = states[:, 3]
    dphi = np.diff(np.unwrap(states[:, 2])) / dt
    accel = np.diff(speed) / dt
    jerk = np.diff(accel) / dt
    return {
        "distance": distance,
        "speed_mean": float(speed.mean()),
        "speed_std": float(speed.std()),
        "angular_velocity_std": float(dphi.std()) if len(dphi) else 0.0,
        "jerk_rms": float(np.sqrt(np.mean(jerk ** 2))) if len(jerk) else 0.0,
    }


def aggregate(rows: list[dict[str, Any]]) -> dict[str, float]:
    """Aggregate per-episode rows (see the module docstring)."""
    n = len(rows)
    if n == 0:
        return {k: math.nan for k in AGGREGATES} | {"episodes": 0}

    def mean(key: str, where: list[dict[str, Any]] | None = None) -> float:
        vals = [float(r[key]) for r in (rows if where is None else where)]
        vals = [v for v in vals if not math.isnan(v)]
        return float(np.mean(vals)) if vals else math.nan

    successes = [r for r in rows if r["success"]]
    return {
        "episodes": n,
        "success_rate": len(successes) / n,
        "at_fault_rate": sum(bool(r["at_fault"]) for r in rows) / n,
        "collision_rate": sum(r["collision"] != "none" for r in rows) / n,
        "timeout_rate": sum(bool(r["timeout"]) for r in rows) / n,
        "time_to_goal": mean("time_to_goal", successes),
        "distance": mean("distance"),
        "speed_mean": mean("speed_mean"),
        "speed_std": mean("speed_std"),
        "angular_velocity_std": mean("angular_velocity_std"),
        "jerk_rms": mean("jerk_rms"),
        "min_clearance": mean("min_clearance"),
        "min_clearance_worst": float(min(float(r["min_clearance"]) for r in rows)),
        "plan_ms": mean("plan_ms"),
        "cost": mean("cost"),
    }


def format_table(aggs: dict[str, dict[str, float]], title: str = "") -> str:
    """Aggregates of several policies as aligned text, one row per policy."""
    heads = ["policy", "episodes", "success", "at-fault", "collide", "timeout", "t_goal s", "dist m",
             "v mean", "v std", "w std", "jerk rms", "clear m", "clear min", "plan ms", "cost"]
    keys = ["episodes", "success_rate", "at_fault_rate", "collision_rate", "timeout_rate", "time_to_goal",
            "distance", "speed_mean", "speed_std", "angular_velocity_std", "jerk_rms", "min_clearance",
            "min_clearance_worst", "plan_ms", "cost"]
    body = []
    for name, agg in aggs.items():
        cells = [name]
        for k in keys:
            v = agg.get(k, math.nan)
            if k == "episodes":
                cells.append(str(int(v)))
            elif k.endswith("_rate"):
                cells.append(f"{100 * v:.1f}%")
            else:
                cells.append("—" if isinstance(v, float) and math.isnan(v) else f"{v:.3f}")
        body.append(cells)
    widths = [max(len(h), *(len(r[i]) for r in body)) for i, h in enumerate(heads)]
    lines = [title] if title else []
    lines.append("  ".join(h.rjust(w) if i else h.ljust(w) for i, (h, w) in enumerate(zip(heads, widths,
                                                                                       strict=True))))
    for r in body:
        lines.append("  ".join(c.rjust(w) if i else c.ljust(w) for i, (c, w) in enumerate(zip(r, widths,
                                                                                           strict=True))))
    return "\n".join(lines)


def format_rows(rows: list[dict[str, Any]]) -> str:
    """Per-episode rows as aligned text."""
    body = [[(f"{r[c]:.3f}" if isinstance(r[c], float) else str(r[c])) for c in COLUMNS] for r in rows]
    widths = [max(len(c), *(len(b[i]) for b in body)) for i, c in enumerate(COLUMNS)] if body else []
    lines = ["  ".join(c.rjust(w) for c, w in zip(COLUMNS, widths, strict=True))]
    lines += ["  ".join(v.rjust(w) for v, w in zip(b, widths, strict=True)) for b in body]
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------- running
def run_episode(env: Any, policy: Any, seed: int, keep_trace: bool = False,
                frame_hook: Any = None) -> tuple[dict[str, Any], Trace | None]:
    """One seeded episode; returns its row (see the module docstring) and optionally its trace.

    ``frame_hook(env)`` is called after ``reset`` and after every step (e.g. to grab frames).
    """
    u = env.unwrapped
    obs, info = env.reset(seed=seed)
    from agents.expert import PlannerPolicy

    if isinstance(policy, PlannerPolicy):
        policy.reset()
    states = [u.ego_state]
    movers = [u.movers.positions.copy()] if keep_trace else []
    actions, plan_s = [], []
    total = cost = 0.0
    episode_start = np.ones(1, dtype=bool)
    if frame_hook is not None:
        frame_hook(env)
    terminated = truncated = False
    while not (terminated or truncated):
        t0 = time.perf_counter()
        action, _ = policy.predict(obs, state=None, episode_start=episode_start, deterministic=True)
        plan_s.append(time.perf_counter() - t0)
        episode_start = np.zeros(1, dtype=bool)
        obs, reward, terminated, truncated, info = env.step(action)
        total += float(reward)
        cost += float(info.get("cost", 0.0))
        states.append(u.ego_state)
        if keep_trace:
            actions.append(np.asarray(action, dtype=np.float64).reshape(-1))
            movers.append(u.movers.positions.copy())
        if frame_hook is not None:
            frame_hook(env)
    states_arr = np.array(states)
    dt = float(u.dt)
    success = bool(info.get("is_success", False))
    collision = str(info.get("collision", "none"))
    row: dict[str, Any] = {
        "seed": int(seed),
        "success": success,
        "collision": collision,
        "at_fault": bool(collision != "none" and info.get("collision_ego_moving", False)),
        "timeout": bool(truncated and not success and collision == "none"),
        "steps": len(plan_s),
        "time_to_goal": len(plan_s) * dt if success else math.nan,
        **episode_metrics(states_arr, dt),
        "min_clearance": float(info.get("min_clearance", math.nan)),
        "plan_ms": 1e3 * float(np.mean(plan_s)) if plan_s else 0.0,
        "return": total,
        "cost": cost,
    }
    trace = None
    if keep_trace:
        planner_path = policy.planner_path() if isinstance(policy, PlannerPolicy) else None
        trace = Trace(seed=int(seed), times=np.arange(len(states_arr)) * dt, states=states_arr,
                      actions=np.array(actions).reshape(-1, 2), movers=movers,
                      reference_path=u.reference_path, planner_path=planner_path, grid=u.grid, goal=u.goal)
    return row, trace


def evaluate(policy_or_factory: Any, env_id: str, n_episodes: int = 100, seed: int = 0,
             config: dict[str, Any] | None = None, name: str | None = None,
             keep_traces: int = 3, progress: bool = True, workers: int | None = None) -> EvaluationReport:
    """Run ``n_episodes`` seeded episodes (``reset(seed=seed + i)``) of the policy on ``env_id``.

    ``progress``: report the episodes done (and a first run's numba compilation) on stderr.

    ``policy_or_factory`` is any spec of :func:`agents.policies.resolve_policy` ("expert", "classic",
    a ``.zip`` path, an object with ``predict``, or a factory ``env -> policy``). ``config`` goes to
    ``gym.make(env_id, config=...)``. Traces of the first ``keep_traces`` episodes are kept for plots.
    ``workers=K``: the episodes run as Ray tasks, at most K at once (:mod:`agents.distributed`), with
    the serial run's rows in the same order.
    """
    if isinstance(n_episodes, bool) or not isinstance(n_episodes, (int, np.integer)) or n_episodes < 1:
        raise ValueError(f"n_episodes must be a positive integer, got {n_episodes!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    if workers is not None:
        from agents.distributed import check_workers, evaluate_rows

        rows, traces = evaluate_rows(policy_or_factory, env_id, int(n_episodes), int(seed), config,
                                     keep_traces, check_workers(workers))
        return EvaluationReport(name or policy_label(policy_or_factory), env_id, rows, traces, config)
    env = make_env(env_id, config)
    label = name or policy_label(policy_or_factory)
    bar = Progress(int(n_episodes), f"evaluate {label} on {env_id}", enabled=progress)
    try:
        with compile_progress(progress), bar:
            policy = resolve_policy(policy_or_factory, env)
            rows, traces = [], []
            for i in range(int(n_episodes)):
                row, trace = run_episode(env, policy, int(seed) + i, keep_trace=i < keep_traces)
                rows.append(row)
                if trace is not None:
                    traces.append(trace)
                bar.update(1, f"{sum(r['success'] for r in rows)} reached the goal")
    finally:
        env.close()
    return EvaluationReport(label, env_id, rows, traces, config)


def compare(policies: dict[str, Any], env_id: str, n_episodes: int = 100, seed: int = 0,
            config: dict[str, Any] | None = None, keep_traces: int = 3, progress: bool = True,
            workers: int | None = None) -> Comparison:
    """:func:`evaluate` each ``{name: spec}`` on the same seeded episodes (``progress``, ``workers``: as
    there)."""
    if not isinstance(policies, dict) or not policies:
        raise ValueError("compare needs a non-empty {name: policy spec} dict")
    reports = {name: evaluate(spec, env_id, n_episodes, seed, config, name=name, keep_traces=keep_traces,
                              progress=progress, workers=workers)
               for name, spec in policies.items()}
    return Comparison(env_id, reports)


def _jsonable(d: dict[str, Any]) -> dict[str, Any]:
    out = {}
    for k, v in d.items():
        if isinstance(v, (np.floating, float)):
            v = None if math.isnan(float(v)) else float(v)
        elif isinstance(v, (np.integer,)):
            v = int(v)
        elif isinstance(v, np.bool_):
            v = bool(v)
        out[k] = v
    return out


def _slug(env_id: str) -> str:
    return env_id.replace("/", "_").replace(":", "_")
