"""BJA* against our A* and the compiled C++ A* (``pyastar2d``) on the Moving AI maps.

For each map the ``--count`` longest scenarios are planned by every configuration, round robin
(per scenario and repeat every configuration runs once in turn, so all see the same machine load;
each keeps its fastest of ``--repeat`` runs); the median time,
nodes expanded, length ÷ the Moving AI (octile) optimum and turns go to
``bja_star.json`` (``benchmarks/scratch/``, or ``benchmarks/results/`` with ``--record``) and a
markdown table is printed. ``pyastar2d`` (optional
``bench`` extra) cuts corners and prices a diagonal like a straight step, so it solves an easier
problem; it is timed only.

    python benchmarks/bja_star.py --count 50 --record
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks._common import add_record_argument, output_path, write_json  # noqa: E402
from benchmarks.planning import REPORT_PER_MAP  # noqa: E402
from planners import GridMap, load_scenarios, plan  # noqa: E402

MAPS = ["street/Boston_0_256", "dao/arena", "dao/den312d", "room/64room_005", "maze/maze512-32-9",
        "random/random512-40-5"]
CONFIGS = {
    "astar": ("astar", {}),
    "bja_star": ("bja_star", {}),
    "bja_star_1": ("bja_star_1", {}),
    "bja_star_2": ("bja_star_2", {}),
    "bja_star_exact": ("bja_star", {"mode": "exact"}),
    # the literal reading: no weight, β = 0.5, the sides head for the meeting node first (λ = 1)
    "bja_star_literal": ("bja_star", {"weight": 1.0, "beta": 0.5, "meeting_weight": 1.0}),
}


def longest(scen_path: Path, count: int):
    scen = load_scenarios(scen_path)
    scen = sorted(scen, key=lambda s: (-s.optimal_length, s.line))
    return scen[:count]


def _pyastar(grid: GridMap):
    """``scenario -> seconds`` of one pyastar2d query (the ``bench`` extra), or None if absent."""
    try:
        import pyastar2d
    except ImportError:
        return None
    weights = np.where(grid.blocked, np.inf, 1.0).astype(np.float32)

    def run(sc) -> float:
        t0 = time.perf_counter()
        pyastar2d.astar_path(weights, (sc.start[1], sc.start[0]), (sc.goal[1], sc.goal[0]),
                             allow_diagonal=True)
        return time.perf_counter() - t0

    return run


def _fixed_cost(grid: GridMap, start: tuple[int, int], method: str, opts: dict, runs: int = 30) -> float:
    """A planner's fixed cost per query: its fastest ``plan()`` call from ``start`` to a free
    neighbour (a query of one or two expansions), seconds."""
    x, y = start
    for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (-1, -1), (1, -1), (-1, 1)):
        if grid.in_bounds((x + dx, y + dy)) and not grid.blocked[y + dy, x + dx]:
            goal = (x + dx, y + dy)
            break
    else:
        return float("nan")
    best = np.inf
    for _ in range(runs):
        t0 = time.perf_counter()
        plan(grid, start, goal, method=method, **opts)
        best = min(best, time.perf_counter() - t0)
    return float(best)


def run_map(name: str, count: int, configs: dict, extra: dict, repeat: int = 3) -> dict:
    grid = GridMap.from_movingai(ROOT / "data" / "movingai" / f"{name}.map")
    scen = longest(ROOT / "data" / "movingai" / f"{name}.map.scen", count)
    out: dict = {"map": name, "size": f"{grid.width}x{grid.height}", "scenarios": len(scen)}
    t0 = time.perf_counter()
    plan(grid, scen[0].start, scen[0].goal, method="bja_star")   # compile + legality masks
    out["first_call_s"] = time.perf_counter() - t0
    # round robin: for each scenario and repeat every configuration runs once in turn, so all of
    # them see the same machine load; each keeps its fastest of `repeat` runs
    rival = _pyastar(grid)
    rival_best = [np.inf] * len(scen)
    best = {label: [np.inf] * len(scen) for label in configs}
    first: dict = {label: [None] * len(scen) for label in configs}
    for i, sc in enumerate(scen):
        for _ in range(repeat):
            for label, (method, opts) in configs.items():
                over = {} if len(opts) else extra.get(method, {})   # overrides: the default rows only
                t1 = time.perf_counter()
                r = plan(grid, sc.start, sc.goal, method=method, **opts, **over)
                # the whole plan() call for every row (result.time_s spans different parts of
                # different planners: A*'s its search, BJA*'s also its set-up and records)
                best[label][i] = min(best[label][i], time.perf_counter() - t1)
                first[label][i] = first[label][i] or r
            if rival is not None:
                rival_best[i] = min(rival_best[i], rival(sc))
    fixed = {label: _fixed_cost(grid, scen[0].start, method, opts if len(opts) else extra.get(method, {}))
             for label, (method, opts) in configs.items()}
    for label in configs:
        times, nodes, ratio, turns, fails = [], [], [], [], 0
        for i, sc in enumerate(scen):
            r = first[label][i]
            if not r.success:
                fails += 1
                continue
            times.append(best[label][i])
            nodes.append(r.expanded)
            ratio.append(r.length / sc.optimal_length)
            turns.append(r.turns)
        per_node = [(t - fixed[label]) / e for t, e in zip(times, nodes, strict=True) if e > 0]
        out[label] = {"median_ms": 1e3 * float(np.median(times)), "median_expanded": float(np.median(nodes)),
                      "fixed_us": 1e6 * fixed[label], "ns_per_expansion": 1e9 * float(np.median(per_node)),
                      "median_length_ratio": float(np.median(ratio)),
                      "max_length_ratio": float(np.max(ratio)),
                      "median_turns": float(np.median(turns)), "failures": fails}
    if rival is not None:
        out["pyastar2d"] = {"median_ms": 1e3 * float(np.median(rival_best))}
    return out


def table(results: list[dict]) -> str:
    labels = [k for k in CONFIGS]
    lines = ["| map | planner | median ms | median expanded | fixed µs | ns / expansion "
             "| length / optimum (median, max) | turns |",
             "|---|---|---:|---:|---:|---:|---|---:|"]
    for res in results:
        for lab in labels:
            r = res[lab]
            lines.append(f"| {res['map']} | {lab} | {r['median_ms']:.2f} | {r['median_expanded']:.0f} | "
                         f"{r['fixed_us']:.1f} | {r['ns_per_expansion']:.0f} | "
                         f"{r['median_length_ratio']:.4f}, {r['max_length_ratio']:.4f} | "
                         f"{r['median_turns']:.0f} |")
        if "pyastar2d" in res:
            ms = res["pyastar2d"]["median_ms"]
            lines.append(f"| {res['map']} | pyastar2d (C++) | {ms:.2f} | | | | | |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=REPORT_PER_MAP,
                    help=f"longest scenarios per map (default {REPORT_PER_MAP}, the report set)")
    ap.add_argument("--maps", nargs="*", default=MAPS)
    ap.add_argument("--repeat", type=int, default=3, help="runs per scenario; the fastest is kept")
    ap.add_argument("--out", default=None, help="JSON output (default: bja_star.json in the output folder)")
    add_record_argument(ap)
    ap.add_argument("--set", nargs="*", default=[], help="bja_star option overrides key=value")
    args = ap.parse_args(argv)
    out = output_path("bja_star.json", args.record, explicit=args.out)
    extra: dict = {}
    for kv in args.set:
        k, _, v = kv.partition("=")
        try:
            val = json.loads(v)
        except json.JSONDecodeError:
            val = v                                  # a bare string such as manhattan or cardinality
        for m in ("bja_star", "bja_star_1", "bja_star_2"):
            extra.setdefault(m, {})[k] = val
    results = [run_map(m, args.count, CONFIGS, extra, args.repeat) for m in args.maps]
    doc = {"count": args.count, "repeat": args.repeat, "overrides": extra, "maps": results}
    write_json(out, doc)
    print(table(results))
    print(f"wrote {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
