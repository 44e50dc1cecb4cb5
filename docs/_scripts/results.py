"""Results pages rendered from ``benchmarks/results/*.json``: no number on them is typed by hand.

Each known file has a renderer that picks its tables; any other JSON file gets a generic page
(flat lists of records become tables, scalar fields a key/value table). A field a renderer expects
and the file lacks shows as ``–``, so a changed benchmark degrades a table, never the build.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

Col = tuple[str, Any, str]  # (header, key | dotted key | callable(row), format spec or "pct" / "int")

#: provenance fields looked for at the top level of a results file
META_KEYS = ("meta", "machine", "provenance", "environment", "versions")


def get(row: Any, key: Any) -> Any:
    if callable(key):
        try:
            return key(row)
        except (KeyError, TypeError, IndexError, ZeroDivisionError):
            return None
    cur = row
    for part in str(key).split("."):
        if not isinstance(cur, dict) or part not in cur:
            return None
        cur = cur[part]
    return cur


def fmt(value: Any, spec: str = "") -> str:
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "**no**"
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if isinstance(value, float) and not math.isfinite(value):
            return str(value)
        if spec == "pct":
            return f"{100 * value:.1f} %"
        if spec == "int":
            return f"{round(value):,}"
        if spec:
            return format(value, spec)
        return f"{value:,}" if isinstance(value, int) else f"{value:.4g}"
    if isinstance(value, (list, tuple)):
        return ", ".join(fmt(v, spec) for v in value)
    if isinstance(value, dict):
        return ", ".join(f"{k}={fmt(v, spec)}" for k, v in value.items()) or "–"
    return str(value).replace("|", "\\|").replace("\n", " ")


def table(rows: Iterable[Any], cols: list[Col]) -> str:
    rows = list(rows)
    if not rows:
        return "*(no rows in the file)*\n"
    head = "| " + " | ".join(h for h, _, _ in cols) + " |"
    sep = "|" + "|".join("---:" if s and s not in ("str",) else "---" for _, _, s in cols) + "|"
    body = ["| " + " | ".join(fmt(get(r, k), s if s != "str" else "") for _, k, s in cols) + " |"
            for r in rows]
    return "\n".join([head, sep, *body]) + "\n"


def kv_table(d: dict[str, Any]) -> str:
    flat = {k: v for k, v in d.items() if not isinstance(v, (dict, list)) or _short(v)}
    if not flat:
        return ""
    return "| field | value |\n|---|---|\n" + "".join(f"| {k} | {fmt(v)} |\n" for k, v in flat.items())


def _short(v: Any) -> bool:
    return isinstance(v, (list, dict)) and len(v) <= 12 and all(
        not isinstance(x, (list, dict)) for x in (v.values() if isinstance(v, dict) else v))


def provenance(data: dict[str, Any]) -> str:
    """What the file says about where it came from (commit, versions, machine), as a table."""
    parts: dict[str, Any] = {}
    for key in META_KEYS:
        if isinstance(data.get(key), dict):
            parts.update({k: v for k, v in data[key].items() if not isinstance(v, (dict, list)) or _short(v)})
    for k, v in data.items():
        if k not in META_KEYS and not isinstance(v, (dict, list)):
            parts[k] = v
    if not parts:
        return ""
    return "??? info \"Provenance (from the file)\"\n\n" + "\n".join(
        "    " + line for line in kv_table(parts).splitlines()) + "\n"


# --------------------------------------------------------------------------------- renderers
def planning(d: dict[str, Any]) -> str:
    out = ["Every registered planner on the longest scenarios of each Moving AI map, A\\* and BA\\* "
           "on every scenario for optimality, and pyastar2d (compiled C++, corner-cutting) on the "
           "same queries, timed in turn per query (round robin). Reproduce: "
           "`python benchmarks/planning.py --record`.\n"]
    if d.get("goals"):
        out += ["## Goals\n", table(d["goals"], [("goal", "goal", "str"), ("map", "map", "str"),
                                                 ("value", "value", ".3g"), ("target", "target", ".3g"),
                                                 ("met", "met", "")])]
    maps = d.get("maps", [])
    out += ["## Every planner\n",
            "Medians over the benchmarked scenarios; length ÷ the Moving AI optimal octile length.\n"]
    for m in maps:
        out += [f"### {m.get('family', '')}/{m.get('map', '')} ({m.get('width')}×{m.get('height')})\n",
                table(m.get("rows", []), [
                    ("planner", "label", "str"), ("median ms", "median_time_ms", ".3f"),
                    ("expanded", "median_expanded", "int"),
                    ("length ÷ optimal", "median_length_ratio", ".4f"),
                    ("max", "max_length_ratio", ".4f"), ("turns", "median_turns", ".1f"),
                    ("solved", lambda r: f"{r['solved']}/{r['queries']}", "str"),
                    ("invalid paths", "invalid_paths", "int")])]
    opt = [m for m in maps if isinstance(m.get("optimality"), dict)]
    if opt:
        out += ["## Optimality\n", "|length − Moving AI optimal| over the scenarios checked.\n",
                table(opt, [("map", "map", "str"), ("scenarios", "optimality.scenarios", "int"),
                            ("A* max error", "optimality.astar.max_abs_error", ".1e"),
                            ("BA* max error", "optimality.bidirectional_astar.max_abs_error", ".1e")])]
    smooth = [dict(s, map=m.get("map")) for m in maps for s in m.get("smoothing", [])]
    if smooth:
        out += ["## Smoothed paths against Theta\\*\n",
                "`smooth_path` without clearance; length ÷ Theta\\*'s length.\n",
                table(smooth, [("map", "map", "str"), ("path", "label", "str"),
                               ("median", "median_length_vs_theta", ".4f"),
                               ("max", "max_length_vs_theta", ".4f"), ("within 2 %", "within_2pct", "pct"),
                               ("smoothing ms", "median_smoothing_ms", ".2f")])]
    return "\n".join(out)


def bja_star(d: dict[str, Any]) -> str:
    out = ["BJA\\* and its ablations against our A\\* on the longest scenarios per map "
           f"({fmt(d.get('count'))} per map, fastest of {fmt(d.get('repeat'))} runs, round robin). "
           "`fixed µs` is the fastest whole call to a free neighbour of the start, `ns / expansion` "
           "the median of (time − fixed) ÷ expanded. Reproduce: `python benchmarks/bja_star.py --record`.\n"]
    rows = []
    for m in d.get("maps", []):
        for name, r in m.items():
            if isinstance(r, dict):
                rows.append(dict(r, map=m.get("map"), planner=name))
    out.append(table(rows, [("map", "map", "str"), ("planner", "planner", "str"),
                            ("median ms", "median_ms", ".2f"), ("expanded", "median_expanded", "int"),
                            ("fixed µs", "fixed_us", ".1f"), ("ns / expansion", "ns_per_expansion", ".0f"),
                            ("length ÷ optimal", "median_length_ratio", ".4f"),
                            ("max", "max_length_ratio", ".4f"), ("turns", "median_turns", ".1f"),
                            ("failures", "failures", "int")]))
    return "\n".join(out)


#: the columns of the post-processing table
POSTPROCESSING_COLS: list[Col] = [
    ("map", "map", "str"), ("planner", "planner", "str"), ("setting", "setting", "str"),
    ("paths", "paths", "int"), ("after LOS", "ratio_redundant", ".3f"),
    ("after Bézier", "ratio_bezier", ".3f"),
    ("turns planner", "turns_planner", ".1f"), ("turns LOS", "turns_redundant", ".1f"),
    ("turns Bézier", "turns_bezier", ".1f"), ("ms", "ms_total", ".2f"),
    ("sharp / corners", lambda r: f"{r['sharp_per_path']:.1f} / {r['corners_per_path']:.1f}", "str"),
    ("min clearance m", "min_clearance_m", ".3f"), ("÷ Theta*", "ratio_vs_theta_star", ".3f")]

#: the columns of the DWA table
DWA_COLS: list[Col] = [
    ("env", "env_id", "str"), ("DWA", "dwa", "str"), ("calls", "calls", "int"),
    ("commands", "samples", "int"),
    ("horizon s", "horizon_s", ".1f"), ("movers mean", "movers_mean", ".1f"),
    ("movers max", "movers_max", "int"), ("median ms", "median_ms", ".3f"), ("p90 ms", "p90_ms", ".3f"),
    ("mean ms", "mean_ms", ".3f")]


def postprocessing(d: dict[str, Any]) -> str:
    intro = ("Planner paths post-processed in the *paper* setting (no clearance or curvature limit) and "
             "for the *car* (the default vehicle's clearance and curvature limit). Ratios are lengths "
             "after line-of-sight removal and after the Bézier corners over the planner's length. "
             "Reproduce: `python benchmarks/postprocessing.py --record`.\n")
    return "\n".join([intro, table(d.get("rows", []), POSTPROCESSING_COLS)])


def dwa(d: dict[str, Any]) -> str:
    intro = ("Milliseconds per DWA control step on the inputs recorded from the expert's seeded episodes "
             "(replayed, compilation excluded). Reproduce: `python benchmarks/dwa.py --record`.\n")
    return "\n".join([intro, table(d.get("results", []), DWA_COLS)])


def env_throughput(d: dict[str, Any]) -> str:
    out = ["Env steps per second in one process, random actions through `gym.make`'s wrappers, resets "
           "included. Reproduce: `python benchmarks/env_throughput.py --record`.\n",
           table(d.get("results", []), [
               ("id", "id", "str"), ("render", "render", "str"), ("movers", "movers", "int"),
               ("beams", "lidar_beams", "int"), ("steps/s", "steps_per_s", "int"),
               ("without resets", "steps_per_s_excluding_resets", "int"), ("reset ms", "reset_ms", ".2f")])]
    if isinstance(d.get("profile_us"), dict):
        out += ["## Where a step's time goes (µs)\n",
                table([{"part": k, "us": v} for k, v in d["profile_us"].items()],
                      [("part", "part", "str"), ("µs", "us", ".1f")])]
    return "\n".join(out)


AGG_COLS: list[Col] = [
    ("episodes", "episodes", "int"), ("success", "success_rate", "pct"), ("at-fault", "at_fault_rate", "pct"),
    ("collisions", "collision_rate", "pct"), ("timeouts", "timeout_rate", "pct"),
    ("time to goal s", "time_to_goal", ".1f"), ("speed mean", "speed_mean", ".2f"),
    ("speed std", "speed_std", ".2f"), ("yaw-rate std", "angular_velocity_std", ".3f"),
    ("jerk rms", "jerk_rms", ".2f"), ("min clearance", "min_clearance", ".2f"),
    ("worst clearance", "min_clearance_worst", ".2f"), ("plan ms/step", "plan_ms", ".2f"),
    ("cost", "cost_rate", "pct")]


def _agg_cols(rows: list[dict]) -> list[Col]:
    """The aggregate columns, without those no row has (e.g. a cost an older file lacks)."""
    return [c for c in AGG_COLS if any(get(r, c[1]) is not None for r in rows)]


def evaluation(d: dict[str, Any]) -> str:
    out = ["The expert (BJA\\* + improved DWA) and the classic baseline (A\\* + classic DWA) on the same "
           f"seeded episodes (episode *i* is `reset(seed={fmt(d.get('seed'))} + i)`). "
           "\"steps/s\" is env steps per wall second of the whole loop, planning included. Reproduce: "
           "`python benchmarks/evaluation.py --record`.\n"]
    sections = (("envs", "With their movers", ""),
                ("static", "Static scenes", f" with `{json.dumps(d.get('static_config') or {})}`"))
    for key, heading, suffix in sections:
        if d.get(key):
            out.append(f"## {heading}\n")
        for env_id, policies in d.get(key, {}).items():
            rows = [dict(p.get("aggregates", {}), policy=name, steps_per_s=get(p, "speed.steps_per_s"))
                    for name, p in policies.items()]
            out += [f"### `{env_id}`{suffix}\n",
                    table(rows, [("policy", "policy", "str"), *_agg_cols(rows),
                                 ("steps/s", "steps_per_s", "int")])]
    return "\n".join(out)


def _goals(d: dict[str, Any]) -> list[str]:
    """The matrix's goals per scenario (:func:`agents.protocol.matrix_goals`), from the comparison
    tables, and the generalization goal."""
    from agents.protocol import generalization_goal, matrix_goals

    rows = []
    for k, v in d.get("compare", {}).items():
        if "expert" not in v.get("table", {}):
            continue
        g = matrix_goals(v["table"])
        rows.append({"scenario": k, "bc": g["bc_success_score"], "bc_met": g["bc_goal_met"],
                     "at_expert": ", ".join(g["at_expert"]) or "none", "learned_met": g["learned_goal_met"]})
    for k, v in d.get("generalization", {}).items():
        if "expert" in v.get("table", {}):
            g = generalization_goal(v["table"])
            rows.append({"scenario": f"{k}, test maps", "bc": g["test_success_score"],
                         "bc_met": g["goal_met"], "at_expert": f"best learned: {g['best']}",
                         "learned_met": None})
    if not rows:
        return []
    return ["## Goals\n",
            "Success scores are 100 × success ÷ the expert's (time scores: 100 × the expert's time to goal "
            "÷ the policy's). Goals: BC ≥ 90; a learned policy with success score ≥ 100 and time score "
            "> 100; on GridMap's held-out test maps, a learned policy ≥ 90 (the score column is then "
            "the best learned policy's).\n",
            table(rows, [("scenario", "scenario", "str"), ("BC success score", "bc", ".1f"),
                         ("BC goal met", "bc_met", ""),
                         ("learned at the expert's success, faster", "at_expert", "str"),
                         ("learned goal met", "learned_met", "")])]


def rl(d: dict[str, Any]) -> str:
    out = ["Behaviour cloning (DAgger) per scenario, PPO from the clone and from scratch, and one "
           "comparison of every policy on the same report episodes. Reproduce: "
           "`python benchmarks/rl.py --stage all --record`, then `--stage throughput --record`.\n"]
    bc = d.get("bc", {})
    if bc:
        rows = [dict(v, scenario=k) for k, v in bc.items()]
        out += ["## Behaviour cloning\n", table(rows, [
            ("scenario", "scenario", "str"), ("observation", lambda r: (r.get("config") or {}).get(
                "observation", {}).get("type", "flat"), "str"),
            ("labelled episodes", "demo_episodes", "int"),
            ("rounds", lambda r: " + ".join(str(x["episodes"]) for x in r["dagger_rounds"]), "str"),
            ("selected iterate", "dagger_selected_iterate", "int"),
            ("expert success", "expert.success_rate", "pct"), ("BC success", "bc.success_rate", "pct"),
            ("BC ÷ expert", "bc_over_expert_success", ".2f"), ("goal met", "goal_met", ""),
            ("report seeds from", "eval_seed", "int"),
            ("collect + clone s", "wall_s.collect_and_clone", ".0f")])]
        for k, v in bc.items():
            rounds = v.get("dagger_rounds", [])
            if rounds:
                out += [f"### DAgger iterates, {k}\n",
                        "Success of each iterate on the selection episodes "
                        f"(seeds from {fmt(get(v, 'dagger_selection.seed'))}), which are not reported.\n",
                        table(rounds, [("round", "round", "int"), ("episodes", "episodes", "int"),
                                       ("steps", "steps", "int"), ("driver success", "driver_success", "pct"),
                                       ("selection success", "select_success", "pct"),
                                       ("per cloning seed", "candidate_success", ".3f")])]
    training = d.get("training", {})
    if training:
        rows = [dict(v, run=run, scenario=name,
                     last_success=(v.get("curve", {}).get("success_rate") or [None])[-1])
                for name, runs in training.items() for run, v in runs.items()]
        out += ["## Training runs\n",
                "Every learned policy's run per scenario; the learning curve is evaluated on seeds "
                "30000 + i, not on the report seeds.\n", table(rows, [
                    ("scenario", "scenario", "str"), ("run", "run", "str"), ("algorithm", "algo", "str"),
                    ("steps", "timesteps", "int"), ("budget", "budget_timesteps", "int"),
                    ("stopped at the expert's success", "stopped_early", ""),
                    ("last curve success", "last_success", "pct"), ("wall s", "wall_s", ".0f"),
                    ("steps/s", "steps_per_s", "int")])]
    ppo = d.get("ppo", {}) if not training else {}
    if ppo:
        rows = [dict(v, run=k) for k, v in ppo.items()]
        out += ["## PPO\n", table(rows, [
            ("run", "run", "str"), ("env", "env_id", "str"), ("steps", "timesteps", "int"),
            ("budget", "budget_timesteps", "int"), ("wall s", "wall_s", ".0f"),
            ("steps/s", "steps_per_s", "int"),
            ("stopped at the expert's success", "stopped_early", ""), ("VecEnv", "vec_env", "str")])]
    for k, v in d.get("compare", {}).items():
        rows = [dict(a, policy=name) for name, a in v.get("table", {}).items()]
        out += [f"## Comparison: `{v.get('env_id', k)}`\n",
                f"{fmt(v.get('eval_episodes'))} episodes, seeds {fmt(v.get('eval_seed'))} + i.\n",
                table(rows, [("policy", "policy", "str"), *_agg_cols(rows)])]
    out += _goals(d)
    for k, v in d.get("generalization", {}).items():
        rows = [{"policy": p, **{f"{split}_{m}": row[split].get(m) for split in ("train", "test")
                                 for m in ("success_rate", "at_fault_rate", "time_to_goal")}}
                for p, row in v.get("table", {}).items()]
        out += [f"## Generalization: `{v.get('env_id', k)}`\n",
                f"Learned policies trained on the train maps only; {fmt(v.get('eval_episodes'))} episodes "
                f"per split, seeds {fmt(v.get('eval_seed'))} + i.\n",
                table(rows, [("policy", "policy", "str"),
                             ("success, train maps", "train_success_rate", "pct"),
                             ("success, test maps", "test_success_rate", "pct"),
                             ("at fault, test", "test_at_fault_rate", "pct"),
                             ("time to goal, train (s)", "train_time_to_goal", ".1f"),
                             ("time to goal, test (s)", "test_time_to_goal", ".1f")])]
    stages = d.get("stages", {})
    if stages:
        rows = [{"stage": st, "scenarios": key, "wall_s": run.get("wall_s"),
                 "commit": str(get(run, "provenance.git_commit") or "")[:8]}
                for st, runs in stages.items() for key, run in runs.items()]
        total = sum(float(r["wall_s"] or 0) for r in rows)
        out += ["## Stage runs\n", f"Wall time of each recorded stage run; {total / 3600:.2f} h in all "
                "(runs of disjoint scenario sets may have run side by side).\n",
                table(rows, [("stage", "stage", "str"), ("scenarios", "scenarios", "str"),
                             ("wall s", "wall_s", ".0f"), ("commit", "commit", "str")])]
    thr = d.get("throughput", {})
    if thr:
        out += ["## PPO training throughput\n",
                table([dict(v, name=k) for k, v in thr.items()],
                      [("VecEnv, torch threads", "name", "str"), ("steps", "steps", "int"),
                       ("envs", "n_envs", "int"), ("steps/s", "steps_per_s", "int")])]
    return "\n".join(out)


def _options(o: Any) -> str:
    return ", ".join(f"`{k}={v}`" for k, v in o.items()) if isinstance(o, dict) and o else "–"


def sweep(d: dict[str, Any], stem: str) -> str:
    """A BJA* parameter sweep: its grid's best on the tuning set and the current defaults, on both sets."""
    sets = d.get("sets", {})
    best, held = d.get("best", {}), d.get("best_held_out", {})
    dft, dft_held = d.get("defaults", {}), d.get("defaults_held_out", {})
    grid = "; ".join(f"`{k}` ∈ {{{fmt(v)}}}" for k, v in d.get("grid", {}).items()) or "–"
    fixed = f" with {_options(d['fixed'])}" if d.get("fixed") else ""
    command = "python benchmarks/bja_star_sweep.py " + (
        "--record" if stem == "bja_star_sweep" else
        f"--grid '{json.dumps(d.get('grid', {}))}' --output benchmarks/results/{stem}.json")
    out = [f"A sweep of BJA\\*'s fast mode (`benchmarks/bja_star_sweep.py`) over the grid {grid}"
           f"{fixed}. Tuning set: {fmt(sets.get('tune'))}, "
           f"{fmt(d.get('per_map'))} per map. Held-out set: {fmt(sets.get('held_out'))}. Nodes are "
           "the median nodes expanded ÷ our A\\*'s on the same scenarios, length the median length ÷ "
           "the Moving AI octile optimum; *feasible*: median length ≤ 1 on every map of the tuning "
           "set; the *grid best* is the feasible configuration with the smallest worst node ratio over "
           f"the street, game and room maps, and the sweep picks it unless the current defaults, ranked "
           f"the same way, beat it. Reproduce: `{command}`.\n",
           *([] if sets else [
               "!!! warning \"Recorded before the sweep tuned off the report set\"\n"
               "    This file's tuning set was the even ranks of each map's 50 longest scenarios and "
               "its held-out set the odd ranks: both are halves of the report set, and the current "
               "defaults were not run (BJA* as it was then). Rerun the command above to replace it.\n"]),
           f"- **The grid best** (on the tuning set): {_options(best.get('options'))}",
           f"- **BJA\\*'s current defaults**: {_options(dft.get('options'))}",
           f"- **On the tuning set, the sweep picks the current defaults over every configuration of "
           f"its grid**: {fmt(d.get('defaults_chosen'))}\n"]
    summary = [dict(r, name=name, set=label) for name, label, r in (
        ("grid best", "tuning", best), ("grid best", "held out", held),
        ("defaults", "tuning", dft), ("defaults", "held out", dft_held)) if r]
    out.append(table(summary, [("", "name", "str"), ("set", "set", "str"), ("feasible", "feasible", ""),
                               ("worst nodes (street, game, room)", "worst_halving_nodes", ".3f"),
                               ("worst length", "worst_length", ".4f")]))
    maps = list(dict.fromkeys([*held.get("maps", {}), *best.get("maps", {})]))
    rows = []
    for name in maps:
        row: dict[str, Any] = {"map": name, "family": get(held, f"maps.{name}.family")}
        for key, r in (("ct", best), ("ch", held), ("dt", dft), ("dh", dft_held)):
            row[key] = get(r, f"maps.{name}")
        rows.append(row)
    out.append("\nPer map (tuning / held out):\n")
    out.append(table(rows, [
        ("map", "map", "str"), ("family", "family", "str"),
        ("scenarios", lambda r: f"{fmt(get(r, 'ct.scenarios'))} / {fmt(get(r, 'ch.scenarios'))}", "str"),
        ("grid best nodes", lambda r: f"{fmt(get(r, 'ct.nodes_vs_astar'), '.3f')} / "
                                      f"{fmt(get(r, 'ch.nodes_vs_astar'), '.3f')}", "str"),
        ("grid best length", lambda r: f"{fmt(get(r, 'ct.length'), '.4f')} / "
                                       f"{fmt(get(r, 'ch.length'), '.4f')}", "str"),
        ("defaults nodes", lambda r: f"{fmt(get(r, 'dt.nodes_vs_astar'), '.3f')} / "
                                     f"{fmt(get(r, 'dh.nodes_vs_astar'), '.3f')}", "str"),
        ("defaults length", lambda r: f"{fmt(get(r, 'dt.length'), '.4f')} / "
                                      f"{fmt(get(r, 'dh.length'), '.4f')}", "str")]))
    configs = sorted(d.get("rows", []),
                     key=lambda r: (not r.get("feasible"), r.get("worst_halving_nodes", 0)))
    out.append(f"\n## Every configuration on the tuning set ({len(configs)}, feasible first)\n")
    out.append(table(configs, [("options", lambda r: _options(r["options"]), "str"),
                               ("feasible", "feasible", ""),
                               ("worst nodes", "worst_halving_nodes", ".3f"),
                               ("worst length", "worst_length", ".4f")]))
    return "\n".join(out)


def _flat_record(v: Any) -> bool:
    return isinstance(v, dict) and bool(v) and all(
        not isinstance(x, (dict, list)) or _short(x) for x in v.values())


def generic(d: Any) -> str:
    """Any results file: its record lists as tables, its scalars as a key/value table."""
    out: list[str] = []

    def walk(node: Any, title: str, depth: int) -> None:
        if isinstance(node, list) and node and all(isinstance(x, dict) for x in node):
            keys = [k for k in dict.fromkeys(k for x in node for k in x)
                    if all(not isinstance(x.get(k), (dict, list)) or _short(x.get(k)) for x in node)]
            out.append(f"{'#' * min(depth, 4)} {title}\n" if title else "")
            if len(node) > 60:
                out.append(f"*{len(node)} rows; the first 60:*\n")
            out.append(table(node[:60], [(k, k, "") for k in keys]))
        elif isinstance(node, dict) and len(node) > 1 and all(_flat_record(v) for v in node.values()):
            # {name: {field: scalar}}: one row per name
            rows = [dict(v, name=k) for k, v in node.items()]
            keys = list(dict.fromkeys(k for r in rows for k in r if k != "name"))
            out.append(f"{'#' * min(depth, 4)} {title}\n" if title else "")
            out.append(table(rows, [("", "name", "str"), *((k, k, "") for k in keys)]))
        elif isinstance(node, dict):
            scalars = {k: v for k, v in node.items() if not isinstance(v, (dict, list)) or _short(v)}
            if depth == 1:  # plain top-level fields are in the provenance box; short dicts here
                for k, v in scalars.items():
                    if isinstance(v, dict) and k not in META_KEYS:
                        out.append(f"## {k}\n\n{kv_table(v)}")
            elif scalars:
                out.append(f"{'#' * min(depth, 4)} {title}\n\n{kv_table(scalars)}")
            for k, v in node.items():
                if isinstance(v, (dict, list)) and not _short(v) and k not in META_KEYS:
                    walk(v, f"{title} / {k}" if title else str(k), depth + 1)

    walk(d, "", 1)
    return "\n".join(out)


#: results file stem -> (page title, renderer)
RENDERERS: dict[str, tuple[str, Callable[[Any], str]]] = {
    "planning": ("Global planning benchmark", planning),
    "bja_star": ("BJA* and its ablations", bja_star),
    "postprocessing": ("Path post-processing", postprocessing),
    "dwa": ("DWA control step", dwa),
    "env_throughput": ("Env throughput", env_throughput),
    "evaluation": ("Expert vs classic baseline", evaluation),
    "rl": ("Reinforcement learning and imitation", rl),
    "bja_star_sweep": ("BJA* defaults: the held-out sweep",
                       lambda d: sweep(d, "bja_star_sweep")),
    "bja_star_sweep_dense": ("BJA* sweep: a separate dense-interval weight",
                             lambda d: sweep(d, "bja_star_sweep_dense")),
    "bja_star_sweep_alternation": ("BJA* sweep: cardinality alternation",
                                   lambda d: sweep(d, "bja_star_sweep_alternation")),
}

#: titles of the files that get the generic page
TITLES: dict[str, str] = {}

#: figures shown on a page, if the file exists: stem -> [(caption, path under benchmarks/results)]
FIGURES: dict[str, list[tuple[str, str]]] = {
    "rl": [("Oncoming: learning curves", "rl_learning_curves.png"),
           *[(f"{s}: learning curves", f"rl_learning_curves_{s}.png")
             for s in ("Crossing", "Mixed", "GridMap")],
           ("Behaviour-cloning loss per epoch", "rl_bc_loss.png")],
    "evaluation": [(f"Seed 0 on {e}: expert and classic", f"evaluation_plots/compare_bjadwa_{e}-v0_seed0.png")
                   for e in ("Oncoming", "Crossing", "Mixed", "GridMap")],
}


def render_file(path: Path) -> tuple[str, str]:
    """``(title, Markdown)`` of one results file."""
    data = json.loads(path.read_text(encoding="utf-8"))
    default = TITLES.get(path.stem, path.stem.replace("_", " ").capitalize())
    title, renderer = RENDERERS.get(path.stem, (default, generic))
    body = renderer(data) if isinstance(data, dict) else generic(data)
    head = [f"# {title}", "",
            f"*Rendered from `benchmarks/results/{path.name}` by `docs/_scripts/results.py`; "
            "every number below is read from that file.*", ""]
    prov = provenance(data) if isinstance(data, dict) else ""
    return title, "\n".join(head) + ("\n" + prov + "\n" if prov else "") + body


def results_pages(results_dir: Path) -> dict[str, str | bytes]:
    """``{docs path: Markdown or image bytes}`` for every results JSON (and the figures shown)."""
    pages: dict[str, str | bytes] = {}
    index = ["# Results", "",
             "Every page here is rendered from a JSON file in `benchmarks/results/` when the docs are "
             "built; rerun a benchmark and rebuild to update it. Timings come from a shared 2-core "
             "machine: read ratios between rows of one run rather than absolute times.", "",
             "| page | file |", "|---|---|"]
    for path in sorted(results_dir.glob("*.json")):
        title, text = render_file(path)
        figs = []
        for caption, rel in FIGURES.get(path.stem, []):
            src = results_dir / rel
            if src.exists():
                name = f"results/img/{src.name}"
                pages[name] = src.read_bytes()
                figs.append(f"![{caption}](img/{src.name})\n\n*{caption}* (`benchmarks/results/{rel}`)\n")
        if figs:
            text += "\n## Figures\n\n" + "\n".join(figs)
        pages[f"results/{path.stem}.md"] = text
        index.append(f"| [{title}]({path.stem}.md) | `{path.name}` |")
    pages["results/index.md"] = "\n".join(index) + "\n"
    return pages
