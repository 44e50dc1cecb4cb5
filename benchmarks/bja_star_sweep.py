"""Parameter sweep of BJA*'s fast mode, tuned off the report set (how its defaults are checked).

Two disjoint sets of Moving AI scenarios per map in ``data/movingai``, ranked by optimal length
(``benchmarks.planning.longest``):

* the *held-out* set is the report set of the planner benchmarks, the
  :data:`~benchmarks.planning.REPORT_PER_MAP` longest scenarios of each map (ranks 0…49; what
  ``benchmarks/planning.py`` and ``benchmarks/bja_star.py`` report). No choice is made on it.
* the *tuning* set is the next ``--per-map`` ranks (50…99 by default), with any scenario whose
  start/goal pair (either way round) is in the report set skipped. A map with no scenarios past
  its report set (``mapf/empty-8-8`` has 32) has no tuning scenarios: it is only checked.

Every configuration of the grid, and the planner's current defaults, runs on the tuning set and
records per map the median nodes expanded ÷ our A*'s (the same scenarios) and the median length
÷ the Moving AI octile optimum. A configuration is *feasible* when its median length is at most
the optimum on every map of the tuning set; feasible ones are ranked by the largest node ratio
over the maps of issue 2's halving goal (street, game, room), and the best (the *choice*) and the
current defaults are then both measured on the held-out report set. The built-in maps' random
pairs (seed ``BUILTIN_SEED``) are not Moving AI scenarios and are not used here. Node counts and
lengths do not depend on the machine's load, so no timing is done here (time per node is
measured by ``benchmarks/planning.py``).

Writes ``bja_star_sweep.json`` (``benchmarks/scratch/``, or ``benchmarks/results/`` with
``--record``): the grid, the scenario ranks of both sets, the choice and the current defaults on
both sets with their per-map numbers, and per configuration its worst ratios; the per-map numbers
of every configuration go to the CSV sidecar ``episodes/bja_star_sweep.csv`` beside it (not
committed).

    python benchmarks/bja_star_sweep.py --record             # the grid below
    python benchmarks/bja_star_sweep.py --grid '{"weight": [1.1, 1.2], "beta": [0, 0.1]}'
"""

from __future__ import annotations

import argparse
import itertools
import json
import statistics
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks._common import (  # noqa: E402
    add_record_argument,
    episodes_path,
    output_path,
    write_json,
    write_rows_csv,
)
from benchmarks.planning import HALVING_FAMILIES, REPORT_PER_MAP, longest, map_suite  # noqa: E402
from planners import GridMap, load_scenarios  # noqa: E402
from planners.api import get_planner  # noqa: E402
from planners.search import bja_star as bja_module  # noqa: E402

#: the default grid: the fast mode's numeric levers (weight, penalty β, band ε, cap d_cap), around
#: the current defaults (which also run beside the grid)
GRID: dict[str, list[Any]] = {
    "weight": [1.5, 2.0, 2.5],
    "beta": [0.02, 0.05, 0.1],
    "epsilon": [2.0, 4.0],
    "d_cap": [6.0, 10.0],
}
#: the two other sweeps (docs/planners/search.md), each with ``--grid`` and ``--output``:
#: ``bja_star_sweep_alternation.json`` {"weight": [1.5, 2.0, 2.5], "beta": [0.02, 0.1],
#: "alternation": ["strict", "cardinality"]} and ``bja_star_sweep_dense.json``
#: {"weight": [1.2, 1.3, 1.5, 2], "dense_weight": [1, 1.05, 1.1], "beta": [0, 0.1]}


def configurations(grid: dict[str, list[Any]]) -> list[dict[str, Any]]:
    """Every combination of the grid's values (invalid ones, d_cap < epsilon, left out)."""
    keys = sorted(grid)
    out = []
    for values in itertools.product(*(grid[k] for k in keys)):
        opt = dict(zip(keys, values, strict=True))
        if opt.get("d_cap", 6.0) < opt.get("epsilon", 2.0):
            continue
        out.append(opt)
    return out


def current_defaults() -> dict[str, Any]:
    """BJA*'s fast-mode defaults for the options the sweeps vary (read from the planner module)."""
    return {"weight": bja_module.DEFAULT_WEIGHT, "dense_weight": bja_module.DEFAULT_DENSE_WEIGHT,
            "beta": bja_module.DEFAULT_BETA, "epsilon": bja_module.DEFAULT_EPSILON,
            "d_cap": bja_module.DEFAULT_D_CAP, "alternation": bja_module.DEFAULT_ALTERNATION}


def _pair(sc: Any) -> frozenset:
    return frozenset((tuple(sc.start), tuple(sc.goal)))


def split_scenarios(scenarios: list, per_map: int) -> dict[str, list]:
    """``{"tune": …, "held_out": …}`` of one map: the held-out set is the report set (the
    :data:`REPORT_PER_MAP` longest), the tuning set the next ``per_map`` by rank whose start/goal
    pair is not in the report set."""
    ranked = longest(scenarios, len(scenarios))
    report = ranked[:REPORT_PER_MAP]
    taken = {_pair(sc) for sc in report}
    tune = [sc for sc in ranked[REPORT_PER_MAP:] if _pair(sc) not in taken][:per_map]
    return {"tune": tune, "held_out": report}


def load_suite(per_map: int) -> list[dict[str, Any]]:
    """Per map: the grid, its two scenario sets (:func:`split_scenarios`) and A*'s node counts."""
    astar = get_planner("astar")
    suite = []
    for family, map_path, scen_path in map_suite():
        grid = GridMap.from_movingai(map_path)
        halves = split_scenarios(load_scenarios(scen_path), per_map)
        suite.append({"family": family, "map": map_path.stem, "grid": grid, "halves": halves,
                      "astar": {h: [astar(grid, s.start, s.goal).expanded for s in sc]
                                for h, sc in halves.items()}})
    return suite


def evaluate(suite: list[dict[str, Any]], options: dict[str, Any], half: str) -> dict[str, Any]:
    """Median nodes ÷ A*'s median nodes, and the median/max length ratio, per map on one set
    (maps without scenarios in that set are left out)."""
    bja = get_planner("bja_star")
    maps = {}
    for m in suite:
        if not m["halves"][half]:
            continue
        nodes, lengths = [], []
        for sc in m["halves"][half]:
            r = bja(m["grid"], sc.start, sc.goal, **options)
            if not r.success:
                raise RuntimeError(f"{m['map']}: bja_star {options} failed on {sc.start}->{sc.goal}")
            nodes.append(r.expanded)
            lengths.append(r.length / sc.optimal_length if sc.optimal_length > 0 else 1.0)
        # the goal's measure: the ratio of the medians
        maps[m["map"]] = {"family": m["family"], "scenarios": len(nodes),
                          "nodes_vs_astar": statistics.median(nodes) / statistics.median(m["astar"][half]),
                          "length": statistics.median(lengths), "max_length": max(lengths)}
    halving = [v["nodes_vs_astar"] for v in maps.values() if v["family"] in HALVING_FAMILIES]
    return {"options": options, "half": half, "maps": maps,
            "feasible": all(v["length"] <= 1.0 for v in maps.values()),
            "worst_halving_nodes": max(halving), "worst_length": max(v["length"] for v in maps.values())}


def choose(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The feasible row with the smallest worst halving-node ratio (none feasible: the shortest)."""
    feasible = [r for r in rows if r["feasible"]]
    if feasible:
        return min(feasible, key=lambda r: r["worst_halving_nodes"])
    return min(rows, key=lambda r: r["worst_length"])


def set_ranks(suite: list[dict[str, Any]]) -> dict[str, Any]:
    """Which ranks each set holds (the docs state them), per map: the tuning set's count."""
    return {"held_out": f"ranks 0-{REPORT_PER_MAP - 1} by optimal length (the report set)",
            "tune": f"the next ranks from {REPORT_PER_MAP}, start/goal pairs of the report set skipped",
            "tune_scenarios": {m["map"]: len(m["halves"]["tune"]) for m in suite},
            "held_out_scenarios": {m["map"]: len(m["halves"]["held_out"]) for m in suite}}


def summary_row(row: dict[str, Any]) -> dict[str, Any]:
    """A configuration's row without its per-map numbers (those go to the CSV sidecar)."""
    return {k: v for k, v in row.items() if k != "maps"}


def per_map_rows(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One flat row per (configuration, map): the options as JSON, then the map's numbers."""
    return [{"options": json.dumps(r["options"], sort_keys=True), "half": r["half"], "map": name, **v}
            for r in rows for name, v in r["maps"].items()]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--grid", type=json.loads, default=GRID, help="JSON {option: [values]}")
    ap.add_argument("--fixed", type=json.loads, default={}, help="JSON options added to every configuration")
    ap.add_argument("--per-map", type=int, default=50,
                    help=f"tuning scenarios per map, the ranks after the {REPORT_PER_MAP} of the report set")
    ap.add_argument("--output", type=Path, default=None,
                    help="JSON output (default: bja_star_sweep.json in the output folder)")
    add_record_argument(ap)
    args = ap.parse_args(argv)
    if args.per_map < 1:
        raise ValueError(f"--per-map must be >= 1, got {args.per_map}")
    out = output_path("bja_star_sweep.json", args.record, explicit=args.output)
    suite = load_suite(args.per_map)
    t0 = time.perf_counter()
    rows = []
    for opt in configurations(args.grid):
        row = evaluate(suite, {**args.fixed, **opt}, "tune")
        rows.append(row)
        print(f"{json.dumps(row['options']):70s} feasible={row['feasible']!s:5s} "
              f"worst halving nodes={row['worst_halving_nodes']:.3f} worst length={row['worst_length']:.4f}",
              file=sys.stderr)
    best = choose(rows)
    defaults = current_defaults()
    defaults_tune = evaluate(suite, defaults, "tune")
    doc = {"grid": args.grid, "fixed": args.fixed, "per_map": args.per_map,
           "report_per_map": REPORT_PER_MAP, "sets": set_ranks(suite),
           "best": best, "best_held_out": evaluate(suite, best["options"], "held_out"),
           "defaults": defaults_tune, "defaults_held_out": evaluate(suite, defaults, "held_out"),
           # would the sweep pick the current defaults over every configuration of its grid?
           "defaults_chosen": choose([defaults_tune, *rows]) is defaults_tune,
           "rows": [summary_row(r) for r in rows]}
    doc["seconds"] = time.perf_counter() - t0
    write_json(out, doc)
    write_rows_csv(episodes_path(out), per_map_rows([*rows, defaults_tune]))
    print(f"wrote {out}", file=sys.stderr)
    for label, tune, held in (("best on the tuning set", best, doc["best_held_out"]),
                              ("current defaults", defaults_tune, doc["defaults_held_out"])):
        print(f"{label}: {json.dumps(tune['options'])}")
        for name, h in held["maps"].items():
            v = tune["maps"].get(name)
            t = f"nodes {v['nodes_vs_astar']:.3f} length {v['length']:.4f}" if v else "(no tuning scenarios)"
            print(f"  {name:22s} tune: {t:32s} held out: nodes {h['nodes_vs_astar']:.3f} "
                  f"length {h['length']:.4f}")
    print(f"the sweep picks the current defaults: {doc['defaults_chosen']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
