"""The expert (BJA* + improved DWA) and the classic baseline (A* + classic DWA) over seeded episodes
of the four scenarios with their movers, and of the static scenes (Mixed and GridMap with
``movers=0``), with the env's speed with each policy in the loop.

    python benchmarks/evaluation.py [--episodes 200] [--classic-episodes 200] [--seed 0]
                                    [--envs bjadwa/Oncoming-v0 ... bjadwa/GridMap-v0]
                                    [--static-envs bjadwa/Mixed-v0 bjadwa/GridMap-v0]
                                    [--variants classic_band ...] [--variant-episodes 200]
                                    [--config '{"vehicle": {"min_speed": -0.3}}'] [--tag NAME]
                                    [--merge] [--record]

Episode ``i`` of every policy is ``reset(seed=seed + i)`` (same layouts and traffic for all).
Sections: ``"envs"`` — each env of ``--envs`` with its own movers; ``"static"`` — each env of
``--static-envs`` with ``config={"movers": 0}``. ``--envs none`` / ``--static-envs none`` skip a
section. ``--variants`` adds classic variants (:data:`VARIANTS`: the classic with or without a
part, see docs/comparison.md) to every run of both sections. "steps/s" is env steps divided by the
wall time of the whole evaluation loop (planning + env step, resets included) on one process.
In the static section an episode that starts exactly as an earlier one is not driven again
(:func:`evaluate_static`; ``speed.episodes_driven`` counts the ones driven).

Writes ``evaluation[_TAG].json`` (per section, env and policy: aggregates and speed; ``"policies"``
describes every policy), every episode's row to the CSV sidecar ``episodes/evaluation[_TAG].csv``
beside it (not committed; :mod:`benchmarks.smoothness` reads it), and the speed-profile comparison
plots of seed ``--seed`` to ``evaluation_plots/`` — all in ``benchmarks/scratch/``, or in the
committed ``benchmarks/results/`` with ``--record``. ``--merge`` keeps what an earlier run wrote
there and replaces only the (section, env, policy) entries run now, reading the file as it is at
each save (so runs of disjoint entries can be made one at a time, or side by side into one file);
the JSON's ``"runs"`` lists the provenance of each.
"""

from __future__ import annotations

import argparse
import csv
import functools
import hashlib
import json
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("MPLBACKEND", "Agg")
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from agents.evaluation import (  # noqa: E402
    Comparison,
    EvaluationReport,
    _jsonable,
    evaluate,
    format_table,
    make_env,
    run_episode,
)
from agents.expert import EXPERT_PRESETS, ClassicPolicy  # noqa: E402
from agents.policies import resolve_policy  # noqa: E402
from agents.provenance import provenance  # noqa: E402
from benchmarks._common import (  # noqa: E402
    add_record_argument,
    episodes_path,
    output_path,
    write_json,
    write_rows_csv,
)
from planners.dwa import ClassicDWAConfig  # noqa: E402
from planners.fusion import FusionConfig  # noqa: E402

ENVS = ("bjadwa/Oncoming-v0", "bjadwa/Crossing-v0", "bjadwa/Mixed-v0", "bjadwa/GridMap-v0")
STATIC_ENVS = ("bjadwa/Mixed-v0", "bjadwa/GridMap-v0")
#: the env config of the static scenes
STATIC_CONFIG = {"movers": 0}


def _expert_band(env: Any) -> float:
    """The elastic band's clearance the expert uses in ``env``'s scenario (its preset or the default)."""
    preset = EXPERT_PRESETS.get(type(env.unwrapped).__name__, {}).get("fusion", {})
    return float(preset.get("relax_clearance", FusionConfig().relax_clearance))


#: classic variants: name -> (description, factory env -> policy)
VARIANTS: dict[str, tuple[str, Callable[[Any], Any]]] = {
    "classic_band": (
        "the classic with the expert's elastic band (relax_clearance as in the expert's preset for "
        "the scenario): the one part of the expert's reference path the paper does not name",
        lambda env: ClassicPolicy(env, fusion={"relax_clearance": _expert_band(env)})),
    "classic_fixed_lookahead": (
        "the classic without the per-rollout look-ahead point: every rollout's heading is measured "
        "against one point horizon*v_max + lookahead ahead of the car on the path "
        "(ClassicDWAConfig.lookahead = 0)",
        lambda env: ClassicPolicy(env, ClassicDWAConfig(lookahead=0.0))),
    "classic_no_drive_on": (
        "the classic without the recovery of a car with no reverse gear (driving on out of a stall; "
        "FusionConfig.forward_recovery = False)",
        lambda env: ClassicPolicy(env, fusion={"forward_recovery": False})),
    "classic_before": (
        "the classic as it was before the baseline was made to drive: fixed look-ahead point and no "
        "driving on out of a stall",
        lambda env: ClassicPolicy(env, ClassicDWAConfig(lookahead=0.0), fusion={"forward_recovery": False})),
}
POLICIES = {
    "expert": "ExpertPolicy: BJA* + post-processing + elastic band + improved DWA (Eqs. 9-13, movers "
              "predicted) + gap acceptance, with the scenario's preset",
    "classic": "ClassicPolicy: raw A* path (8-neighbourhood) + classic DWA (Fox et al.; movers seen "
               "where they are), everything else shared with the expert",
    **{k: v[0] for k, v in VARIANTS.items()},
}


def _start_key(env: Any, seed: int) -> bytes | None:
    """A digest of everything an episode's course depends on when it starts with no movers: the grid,
    the ego's state, the goal and the first observation after ``reset(seed=seed)``; ``None`` when
    there are movers (their spawns and patrols draw on the env's random generator later)."""
    obs, _ = env.reset(seed=seed)
    u = env.unwrapped
    if len(u.movers):
        return None
    parts = (u.grid.blocked, np.asarray(u.ego_state, np.float64), np.asarray(u.goal, np.float64),
             np.asarray(obs, np.float64), np.asarray(u.grid.resolution, np.float64))
    return hashlib.sha256(b"".join(np.ascontiguousarray(p).tobytes() for p in parts)).digest()


def evaluate_static(spec: Any, env_id: str, n_episodes: int, seed: int, config: dict[str, Any],
                    name: str, partial: Callable[[EvaluationReport], None] | None = None
                    ) -> tuple[EvaluationReport, int, int]:
    """:func:`agents.evaluation.evaluate` for a scene with no movers, where an episode that starts
    exactly as an earlier one (same :func:`_start_key`: with the planners and the env deterministic,
    it runs the same course) is not driven again — its row is the earlier one's with its own seed.
    Mixed-v0 with ``movers=0`` (built-in start and goal) is one episode under every seed. Returns the
    report, the number of episodes driven and their env steps. ``partial(report)`` is called with
    the episodes so far after every 10th one."""
    env = make_env(env_id, config)
    rows: list[dict[str, Any]] = []
    driven: dict[bytes, dict[str, Any]] = {}
    n_driven = steps = 0
    try:
        policy = resolve_policy(spec, env)
        for i in range(int(n_episodes)):
            key = _start_key(env, seed + i)
            if key is not None and key in driven:
                rows.append({**driven[key], "seed": seed + i})
                continue
            row, _ = run_episode(env, policy, seed + i)
            rows.append(row)
            n_driven += 1
            steps += int(row["steps"])
            if key is not None:
                driven[key] = row
            if partial is not None and (i + 1) % 10 == 0 and i + 1 < n_episodes:
                partial(EvaluationReport(name, env_id, list(rows), [], config))
    finally:
        env.close()
    return EvaluationReport(name, env_id, rows, [], config), n_driven, steps


def _envs(values: list[str]) -> list[str]:
    return [] if values == ["none"] else values


def _read_rows(path: Path) -> list[dict[str, Any]]:
    if not path.is_file():
        return []
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=int, default=200, help="expert episodes per env (0 = skip)")
    ap.add_argument("--classic-episodes", type=int, default=200, help="classic episodes per env (0 = skip)")
    ap.add_argument("--variant-episodes", type=int, default=200, help="episodes per env of each variant")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--envs", nargs="+", default=list(ENVS), help="envs with their movers ('none' = skip)")
    ap.add_argument("--static-envs", nargs="+", default=list(STATIC_ENVS),
                    help="envs run with movers=0 ('none' = skip)")
    ap.add_argument("--variants", nargs="*", default=[], choices=sorted(VARIANTS))
    ap.add_argument("--config", default=None, help="env config (JSON) for every env (static: plus movers=0)")
    ap.add_argument("--tag", default="", help="suffix of the output file name")
    ap.add_argument("--merge", action="store_true",
                    help="keep the entries of an earlier run in the output file, replace the ones run now")
    add_record_argument(ap)
    args = ap.parse_args()
    config = json.loads(args.config) if args.config else None
    path = output_path(f"evaluation{'_' + args.tag if args.tag else ''}.json", args.record)
    results_dir = path.parent
    out: dict[str, Any] = {"seed": args.seed, "config": config, "static_config": STATIC_CONFIG,
                           "policies": POLICIES, "envs": {}, "static": {}}
    if args.merge:
        _merge_base(path, args.seed, config)           # refuse a mismatched file before running
    save = functools.partial(_save, path, merge=args.merge, run_id=f"{os.getpid()}@{time.time():.0f}")
    specs: dict[str, tuple[Any, int]] = {"expert": ("expert", args.episodes),
                                         "classic": ("classic", args.classic_episodes)}
    specs.update({name: (VARIANTS[name][1], args.variant_episodes) for name in args.variants})
    ran: set[tuple[str, str, str]] = set()
    episodes: list[dict[str, Any]] = []
    sections = [("envs", env_id, config) for env_id in _envs(args.envs)]
    static = {**(config or {}), **STATIC_CONFIG}
    sections += [("static", env_id, static) for env_id in _envs(args.static_envs)]
    for section, env_id, cfg in sections:
        reports = {}
        speed = {}
        for name, (spec, n) in specs.items():
            if n <= 0:
                continue
            t0 = time.perf_counter()
            if section == "static":
                def partial(rep: EvaluationReport, section: str = section, env_id: str = env_id,
                            name: str = name, done: list[dict[str, Any]] = episodes) -> None:
                    # the episodes so far, so an interrupted run keeps them (its "episodes" says how many)
                    out[section].setdefault(env_id, {})[name] = {"aggregates": _jsonable(rep.aggregates()),
                                                                 "partial": True}
                    rows = [{"section": section, "env_id": env_id, "policy": name, **_jsonable(r)}
                            for r in rep.rows]
                    save(out, ran | {(section, env_id, name)}, done + rows)

                rep, distinct, steps = evaluate_static(spec, env_id, n, args.seed, cfg, name, partial)
            else:
                rep = evaluate(spec, env_id, n_episodes=n, seed=args.seed, config=cfg, name=name,
                               keep_traces=1)
                distinct, steps = n, sum(int(r["steps"]) for r in rep.rows)
            wall = time.perf_counter() - t0
            speed[name] = {"episodes_driven": distinct, "steps": steps, "wall_s": wall,
                           "steps_per_s": steps / wall}
            reports[name] = rep
            ran.add((section, env_id, name))
            out[section].setdefault(env_id, {})[name] = {"aggregates": _jsonable(rep.aggregates()),
                                                         "speed": speed[name]}
            episodes += [{"section": section, "env_id": env_id, "policy": name, **_jsonable(r)}
                         for r in rep.rows]
            print(f"[{section}] {env_id} {name}: {n} episodes ({distinct} driven), {steps} steps in "
                  f"{wall:.1f} s ({steps / wall:.0f} steps/s)", flush=True)
            save(out, ran, episodes)      # after every policy: a partial run keeps its part
        if not reports:
            continue
        print(format_table({k: r.aggregates() for k, r in reports.items()}, title=f"[{section}] {env_id}"),
              flush=True)
        if section == "envs":
            Comparison(env_id, reports).plot(results_dir / "evaluation_plots")
    save(out, ran, episodes)
    print(f"wrote {path} and {episodes_path(path)}")


def _merge_base(path: Path, seed: int, config: dict[str, Any] | None) -> dict[str, Any]:
    """The earlier run's JSON at ``path`` (``{}`` if none), refused if its seed or config differ."""
    if not path.is_file():
        return {}
    old = json.loads(path.read_text())
    if old.get("seed") != seed or old.get("config") != config:
        raise ValueError(f"--merge: {path} was run with seed {old.get('seed')} and config "
                         f"{old.get('config')}, not {seed} and {config}")
    return old


def _save(path: Path, out: dict[str, Any], ran: set[tuple[str, str, str]], rows: list[dict[str, Any]],
          merge: bool = False, run_id: str = "") -> None:
    """Write the JSON (this run's entries, with its provenance in ``"runs"``) and the episodes CSV.

    With ``merge``, the file as it is *now* is read and only the (section, env, policy) entries of
    this run replace its own: runs of disjoint entries can go on side by side into one file.
    """
    doc = {**out, "envs": {}, "static": {}}
    runs: list[dict[str, Any]] = []
    kept: list[dict[str, Any]] = []
    if merge:
        old = _merge_base(path, out["seed"], out["config"])
        doc.update({k: v for k, v in old.items() if k not in doc and k != "provenance"})
        for key in ("envs", "static"):
            doc[key] = {env: dict(policies) for env, policies in old.get(key, {}).items()}
        runs = [r for r in old.get("runs", []) if r.get("run_id") != run_id]
        kept = [r for r in _read_rows(episodes_path(path))
                if (r.get("section", "envs"), r.get("env_id"), r.get("policy")) not in ran]
    for key in ("envs", "static"):
        for env, policies in out[key].items():
            doc[key].setdefault(env, {}).update(policies)
    doc["runs"] = [*runs, {"run_id": run_id, "entries": sorted(f"{s}/{e}/{p}" for s, e, p in ran),
                           "provenance": provenance()}]
    write_json(path, doc)
    write_rows_csv(episodes_path(path), kept + rows)


if __name__ == "__main__":
    main()
