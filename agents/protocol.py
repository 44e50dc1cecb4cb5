"""The report protocol for anyone's agent: ``benchmark(policy)`` (``bjadwa benchmark --policy X``).

A protocol is versioned like the env ids (``"bjadwa-v0"``): it fixes the scenarios, their configs,
the episode seeds and the episode count. :func:`benchmark` evaluates a policy under it (with
:func:`agents.evaluation.evaluate`: the same seeded episodes every policy of the reference table
met), prints the policy in one table per scenario beside the reference rows of
``benchmarks/results/rl.json`` (the expert, the classic baseline and the learned policies measured
under the same protocol), and a normalized score per scenario, D4RL's idea with the expert as the
reference:

* ``success_score = 100 · success_rate / expert success_rate``;
* ``time_score = 100 · expert time_to_goal / time_to_goal`` (mean time to goal over successful
  episodes; above 100 is faster than the expert; NaN without a success).

The ``"bjadwa-v0 score"`` is the mean of the per-scenario success scores (and, beside it, of the
time scores). The expert's row comes from the reference file when it was measured under the
protocol (same seeds, episodes and config); otherwise, and in quick mode, the expert is evaluated
on the same episodes.

Only the observation may differ from the protocol's config (``observation=``): it is the agent's
interface, not the task, and does not change the episodes.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from agents.evaluation import aggregate, evaluate, format_table
from agents.policies import policy_label

#: the file with the reference rows (``["compare"][scenario]``), in a source checkout
REFERENCE = Path(__file__).resolve().parents[1] / "benchmarks" / "results" / "rl.json"


@dataclass(frozen=True)
class Protocol:
    """A versioned report protocol: scenario name -> (env id, config), the first episode seed and the
    number of episodes (episode ``i`` is ``reset(seed=seed + i)``)."""

    name: str
    scenarios: dict[str, tuple[str, dict[str, Any]]]
    seed: int
    episodes: int
    quick_episodes: int = 2


PROTOCOLS: dict[str, Protocol] = {
    "bjadwa-v0": Protocol(
        name="bjadwa-v0",
        scenarios={
            "Oncoming": ("bjadwa/Oncoming-v0", {}),
            "Crossing": ("bjadwa/Crossing-v0", {}),
            "Mixed": ("bjadwa/Mixed-v0", {}),
            # held-out generated maps; learned policies train on the "train" pool
            "GridMap": ("bjadwa/GridMap-v0", {"maps": "test"}),
        },
        seed=50_000,
        episodes=200,
    ),
}
#: the current protocol
DEFAULT_PROTOCOL = "bjadwa-v0"


def get_protocol(name: str = DEFAULT_PROTOCOL) -> Protocol:
    """The protocol called ``name``; ``ValueError`` naming the known ones otherwise."""
    if name not in PROTOCOLS:
        raise ValueError(f"unknown benchmark protocol {name!r}; known: {sorted(PROTOCOLS)}")
    return PROTOCOLS[name]


def scenario_config(protocol: Protocol, scenario: str, observation: Any = None) -> dict[str, Any]:
    """The protocol's env config for ``scenario`` with the agent's ``observation`` (a type name such as
    ``"conflict"`` or a dict of observation keys) merged in."""
    if scenario not in protocol.scenarios:
        raise ValueError(f"protocol {protocol.name!r} has no scenario {scenario!r}; its scenarios are "
                         f"{list(protocol.scenarios)}")
    config = json.loads(json.dumps(protocol.scenarios[scenario][1]))
    if observation is not None:
        if isinstance(observation, str):
            observation = {"type": observation}
        if not isinstance(observation, dict):
            raise ValueError(f"observation must be a type name or a dict of observation keys, got "
                             f"{type(observation).__name__}")
        config["observation"] = dict(observation)
    return config


def _task(config: dict[str, Any] | None) -> dict[str, Any]:
    """A config without its observation keys (what the reference rows must share with the protocol)."""
    return {k: v for k, v in (config or {}).items() if k != "observation"}


def reference_rows(protocol: Protocol, scenario: str, path: str | Path | None = None) -> dict[str, dict]:
    """The ``rl.json`` rows (policy -> aggregates) of ``scenario`` measured under ``protocol``; empty
    when the file has none (or they were measured on other seeds, episodes or configs)."""
    path = Path(path) if path is not None else REFERENCE
    if not path.is_file():
        return {}
    try:
        entry = json.loads(path.read_text()).get("compare", {}).get(scenario)
    except json.JSONDecodeError as exc:
        raise ValueError(f"reference file {path}: not valid JSON ({exc})") from exc
    if not entry:
        return {}
    if (entry.get("eval_seed") != protocol.seed or entry.get("eval_episodes") != protocol.episodes
            or _task(entry.get("config")) != _task(protocol.scenarios[scenario][1])):
        return {}
    return {name: {k: (math.nan if v is None else v) for k, v in row.items()}
            for name, row in entry.get("table", {}).items()}


def normalized_score(agg: dict[str, float], expert: dict[str, float]) -> dict[str, float]:
    """``success_score`` and ``time_score`` of a policy's aggregates against the expert's (see the
    module docstring)."""
    es, et = expert.get("success_rate", math.nan), expert.get("time_to_goal", math.nan)
    s, t = agg.get("success_rate", math.nan), agg.get("time_to_goal", math.nan)
    success = 100.0 * s / es if es and es == es else math.nan
    time = 100.0 * et / t if t and t == t and et == et else math.nan
    return {"success_score": success, "time_score": time}


#: the learned policies of the benchmark matrix (``benchmarks/rl.py``), in table order
LEARNED_POLICIES = ("bc", "ppo_bc", "ppo_bc_full", "ppo_scratch", "sac")
#: issue goals of the matrix, as normalized scores: BC reaches this share of the expert's success
BC_GOAL_SCORE = 90.0


def matrix_goals(table: dict[str, dict[str, float]]) -> dict[str, Any]:
    """The matrix's goals for one scenario's comparison table (policy -> aggregates, with an
    ``expert`` row): ``bc_success_score`` and ``bc_goal_met`` (BC ≥ :data:`BC_GOAL_SCORE` % of the
    expert's success); ``at_expert`` — the learned policies with the expert's success or more and a
    shorter mean time to goal (success score ≥ 100, time score > 100) — and ``learned_goal_met``
    (at least one such policy)."""
    expert = table.get("expert")
    if expert is None:
        raise ValueError(f"the table has no 'expert' row (rows: {sorted(table)})")
    scores = {p: normalized_score(table[p], expert) for p in LEARNED_POLICIES if p in table}
    bc = scores.get("bc", {}).get("success_score", math.nan)
    at_expert = [p for p, s in scores.items() if s["success_score"] >= 100.0 and s["time_score"] > 100.0]
    return {"bc_success_score": bc, "bc_goal_met": bool(bc >= BC_GOAL_SCORE), "scores": scores,
            "at_expert": at_expert, "learned_goal_met": bool(at_expert)}


def generalization_goal(table: dict[str, dict[str, dict[str, float]]]) -> dict[str, Any]:
    """The generalization goal on a ``policy -> {"train", "test"} -> aggregates`` table: the best
    learned policy's test-map success score against the expert's test-map success, and whether it is
    ≥ :data:`BC_GOAL_SCORE` (0.9× the expert's)."""
    expert = table.get("expert", {}).get("test")
    if expert is None:
        raise ValueError(f"the table has no expert test-map row (rows: {sorted(table)})")
    scores = {p: normalized_score(table[p]["test"], expert)["success_score"]
              for p in LEARNED_POLICIES if p in table}
    valid = {p: s for p, s in scores.items() if s == s}
    best = max(valid, key=valid.get) if valid else None
    score = valid[best] if best else math.nan
    return {"best": best, "test_success_score": score, "goal_met": bool(score >= BC_GOAL_SCORE)}


def _mean(values: list[float]) -> float:
    vals = [v for v in values if v == v]
    return sum(vals) / len(vals) if len(vals) == len(values) and vals else math.nan


@dataclass
class ScenarioResult:
    """One scenario of a benchmark run: the policy's aggregates and per-episode rows, the reference
    rows and the normalized score."""

    scenario: str
    env_id: str
    config: dict[str, Any]
    episodes: int
    aggregates: dict[str, float]
    rows: list[dict[str, Any]]
    reference: dict[str, dict[str, float]]
    expert_source: str
    score: dict[str, float]


@dataclass
class BenchmarkResult:
    """A policy under a protocol: per-scenario results and the overall score."""

    protocol: str
    policy: str
    quick: bool
    scenarios: dict[str, ScenarioResult] = field(default_factory=dict)

    @property
    def score(self) -> dict[str, float]:
        """The ``<protocol> score``: means of the per-scenario success and time scores."""
        return {"success_score": _mean([r.score["success_score"] for r in self.scenarios.values()]),
                "time_score": _mean([r.score["time_score"] for r in self.scenarios.values()])}

    def table(self) -> str:
        """One aggregate table per scenario (the reference rows, then the policy) and the scores."""
        parts = []
        for r in self.scenarios.values():
            rows = {**r.reference, f"{self.policy} (yours)": r.aggregates}
            quick = " (quick)" if self.quick else ""
            title = (f"{r.env_id} — {self.protocol}{quick}: {r.episodes} episodes, "
                     f"seeds {get_protocol(self.protocol).seed}+i; expert row: {r.expert_source}")
            parts.append(format_table(rows, title=title))
        lines = [f"normalized score of {self.policy} ({self.protocol}; 100 = the expert)",
                 f"{'scenario':<10}  {'success':>8}  {'time':>8}"]
        for name, r in self.scenarios.items():
            lines.append(f"{name:<10}  {_fmt(r.score['success_score']):>8}  {_fmt(r.score['time_score']):>8}")
        total = self.score
        lines.append(f"{self.protocol + ' score':<10}  {_fmt(total['success_score']):>8}  "
                     f"{_fmt(total['time_score']):>8}")
        return "\n\n".join(parts + ["\n".join(lines)])

    def to_dict(self) -> dict[str, Any]:
        from agents.evaluation import _jsonable

        return {"protocol": self.protocol, "policy": self.policy, "quick": self.quick,
                "score": _jsonable(self.score),
                "scenarios": {name: {"env_id": r.env_id, "config": r.config, "episodes": r.episodes,
                                     "aggregates": _jsonable(r.aggregates), "score": _jsonable(r.score),
                                     "expert_source": r.expert_source,
                                     "reference": {k: _jsonable(v) for k, v in r.reference.items()},
                                     "rows": [_jsonable(row) for row in r.rows]}
                              for name, r in self.scenarios.items()}}

    def to_json(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.to_dict(), indent=2) + "\n")
        return path


def _fmt(v: float) -> str:
    return "—" if v != v else f"{v:.1f}"


def benchmark(policy: Any, protocol: str = DEFAULT_PROTOCOL, scenarios: list[str] | None = None,
              observation: Any = None, quick: bool = False, reference: str | Path | None = None,
              name: str | None = None, verbose: bool = False) -> BenchmarkResult:
    """Evaluate ``policy`` (any spec :func:`agents.evaluation.evaluate` accepts: ``"expert"``,
    ``"classic"``, an SB3 ``.zip`` path, an object with ``predict`` or a factory ``env -> policy``)
    under ``protocol`` on each of its scenarios (or those named in ``scenarios``).

    ``observation`` (a type name or observation keys) is the agent's observation; ``quick`` runs the
    protocol's few quick episodes (a smoke run: its scores are no report); ``reference`` is the
    ``rl.json`` with the reference rows (default: the checkout's ``benchmarks/results/rl.json``).
    """
    proto = get_protocol(protocol)
    names = list(proto.scenarios) if scenarios is None else list(scenarios)
    if not names:
        raise ValueError("benchmark needs at least one scenario")
    label = name or policy_label(policy)
    episodes = proto.quick_episodes if quick else proto.episodes
    result = BenchmarkResult(proto.name, label, bool(quick))
    for scenario in names:
        config = scenario_config(proto, scenario, observation)
        env_id = proto.scenarios[scenario][0]
        report = evaluate(policy, env_id, n_episodes=episodes, seed=proto.seed, config=config or None,
                          name=label, keep_traces=0)
        agg = report.aggregates()
        ref = {} if quick else reference_rows(proto, scenario, reference)
        if "expert" in ref:
            expert, source = ref["expert"], "reference file"
        elif isinstance(policy, str) and policy == "expert":
            expert, source = agg, "this run"
        else:
            expert_rows = evaluate("expert", env_id, n_episodes=episodes, seed=proto.seed,
                                   config=_task(config) or None, name="expert", keep_traces=0).rows
            expert, source = aggregate(expert_rows), "evaluated on the same episodes"
            ref = {"expert": expert, **{k: v for k, v in ref.items() if k != "expert"}}
        result.scenarios[scenario] = ScenarioResult(scenario, env_id, config, episodes, agg, report.rows,
                                                    ref, source, normalized_score(agg, expert))
        if verbose:
            print(f"[{proto.name}] {scenario}: success {agg['success_rate']:.3f}", flush=True)
    return result
