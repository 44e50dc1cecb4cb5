"""Global planning benchmark on the Moving AI maps (issue 2: optimality, speed, path quality).

Runs every registered planner that imports (the paper's rows of ``planners.tables.PAPER_METHODS``
plus Dijkstra) on the longest scenarios of every map in ``data/movingai`` and reports per map and
planner: median time, nodes expanded, length ÷ the Moving AI optimal (octile) length, and turns.
Beside them, the compiled C++ A* of PyPI ``pyastar2d`` on the same queries — it cuts corners and
prices a diagonal step like a straight one, so it solves an easier problem than ours; its
"corner cuts" column counts the returned paths that break our validity rule.

Also measured in the same run:

* optimality: exact A* and BA* on *every* scenario of every map, maximum |length − optimal|;
* smoothed paths (``planners.smoothing.smooth_path``, no clearance) of A* and, when available,
  BJA* against Theta*'s length (goal: within 2 %);
* the built-in maps (``planners.maps``): every planner from the default endpoints and from
  :data:`BUILTIN_PAIRS` random free pairs per map (seed :data:`BUILTIN_SEED`, a report seed: no
  option was tuned on it) — turns, length, the ablations of Table 3;
* "no path": every planner on a 1000×1000 grid whose goal is walled in, each on a fresh copy of
  the grid (so each pays its per-grid set-up) and again on the same grid.

``goals`` holds issue 10's measured goals (items 2–6), each with its value, target and whether it
is met.

Times: ``time.perf_counter`` around the planner call (``planners.api.get_planner(method)(grid,
start, goal)``; for pyastar2d the raw compiled call on pre-flattened weights), the minimum of
``--repeat`` runs per query, after a warm-up that compiles every numba kernel. Writes
``planning.json`` (``benchmarks/scratch/``, or the committed ``benchmarks/results/`` with
``--record``) and prints Markdown tables (the docs'
``results/planning`` page renders the committed file).

    python benchmarks/planning.py --record   # full: 50 longest per map, all scenarios for optimality
    python benchmarks/planning.py --quick    # development: 10 longest per map, 50 for optimality
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks._common import add_record_argument, output_path, write_json  # noqa: E402
from planners import GridMap, load_scenarios, map_for_scenario, validate_path  # noqa: E402
from planners.api import METHODS, get_planner  # noqa: E402
from planners.geometry import count_turns, path_length  # noqa: E402
from planners.tables import PAPER_METHODS  # noqa: E402

MOVINGAI = ROOT / "data" / "movingai"
#: the rows: the paper's planners, then the Dijkstra oracle
VARIANTS: tuple[tuple[str, str, dict[str, Any]], ...] = (*PAPER_METHODS, ("Dijkstra", "dijkstra", {}))
PYASTAR = "pyastar2d (C++, corner-cutting)"
#: maps on which the speed goal against pyastar2d is judged
LARGE = 256
#: the report set on the Moving AI maps: the REPORT_PER_MAP longest scenarios of each map (issue 10
#: item 2); no option is tuned on them (``benchmarks/bja_star_sweep.py`` tunes on the next ranks)
REPORT_PER_MAP = 50
#: random free start/goal pairs per built-in map, and their seed (a report seed: tune on others)
BUILTIN_PAIRS = 10
BUILTIN_SEED = 0
#: the street, room and maze maps of the speed goal (issue 10 item 5); random512 is excluded
SPEED_MAPS = ("Boston_0_256", "64room_005", "maze512-32-9")
#: of those, the maps of the expansions goal (not the maze)
EXPANSION_MAPS = ("Boston_0_256", "64room_005")
#: the families of issue 2's node goal (the parameter sweep ranks configurations on them)
HALVING_FAMILIES = ("street", "dao", "room")


def available_variants() -> list[tuple[str, str, dict[str, Any]]]:
    """The rows whose module imports (the BJA* family appears once its module exists)."""
    out = []
    for label, method, options in VARIANTS:
        module = METHODS[method].partition(":")[0]
        try:
            get_planner(method)
        except ModuleNotFoundError as exc:
            if exc.name == module:
                continue
            raise
        out.append((label, method, options))
    return out


def map_suite(names: list[str] | None = None) -> list[tuple[str, Path, Path]]:
    """``(family, map path, scenario path)`` for every scenario file of ``data/movingai`` (only
    those whose ``family/map`` contains one of ``names``, if given)."""
    out = []
    for scen in sorted(MOVINGAI.glob("*/*.scen")):
        map_path = map_for_scenario(scen)
        key = f"{scen.parent.name}/{map_path.stem}"
        if names and not any(n in key for n in names):
            continue
        out.append((scen.parent.name, map_path, scen))
    if names and not out:
        raise ValueError(f"--maps {names}: no map of {MOVINGAI} matches")
    return out


def longest(scenarios: list, n: int) -> list:
    """The ``n`` longest scenarios (by optimal length; file order breaks ties)."""
    order = sorted(range(len(scenarios)), key=lambda i: (-scenarios[i].optimal_length, i))
    return [scenarios[i] for i in order[:n]]


def timed(fn, repeat: int) -> tuple[Any, float]:
    """``(result, minimum wall time over repeat runs)``."""
    best = float("inf")
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return out, best


def summarise(label: str, method: str, times: list[float], expanded: list[int | None],
              ratios: list[float], turns: list[int], n: int, extra: dict[str, Any]) -> dict[str, Any]:
    ok = len(ratios)
    exp = [e for e in expanded if e is not None]
    return {
        "label": label, "method": method, "queries": n, "solved": ok,
        "median_time_ms": statistics.median(times) * 1e3 if times else None,
        "mean_time_ms": statistics.fmean(times) * 1e3 if times else None,
        "median_expanded": float(statistics.median(exp)) if exp else None,
        "median_length_ratio": statistics.median(ratios) if ratios else None,
        "max_length_ratio": max(ratios) if ratios else None,
        "median_turns": float(statistics.median(turns)) if turns else None,
        **extra,
    }


def bench_map(grid: GridMap, scenarios: list, variants: list, repeat: int,
              rival=None) -> tuple[list[dict[str, Any]], dict[str, dict[int, Any]]]:
    """Rows of every variant (and of ``rival(scenario)``, e.g. pyastar2d) on ``scenarios``.

    Round robin: for each scenario and repeat every planner runs once in turn, so all of them see
    the same machine load; each keeps its fastest of ``repeat`` runs. Also returns, per method run
    with default options, its successful results by scenario index (for the smoothing rows).
    """
    fns = [get_planner(method) for _, method, _ in variants]
    n = len(scenarios)
    best = [[float("inf")] * n for _ in variants]
    out: list[list[Any]] = [[None] * n for _ in variants]
    rival_best = [float("inf")] * n
    rival_out: list[Any] = [None] * n
    for i, sc in enumerate(scenarios):
        for _ in range(repeat):
            for k, (_, _, options) in enumerate(variants):
                out[k][i], dt = timed(lambda k=k, sc=sc, options=options:
                                      fns[k](grid, sc.start, sc.goal, **options), 1)
                best[k][i] = min(best[k][i], dt)
            if rival is not None:
                rival_out[i], dt = timed(lambda sc=sc: rival(sc), 1)
                rival_best[i] = min(rival_best[i], dt)
    rows = []
    results: dict[str, dict[int, Any]] = {}
    for k, (label, method, options) in enumerate(variants):
        ratios, turns = [], []
        invalid = 0
        solved = {}
        for i, (sc, r) in enumerate(zip(scenarios, out[k], strict=True)):
            if not r.success:
                continue
            if not validate_path(grid.blocked, r.path, sc.start, sc.goal)[0]:
                invalid += 1
            ratios.append(r.length / sc.optimal_length if sc.optimal_length > 0 else 1.0)
            turns.append(r.turns)
            solved[i] = r
        rows.append(summarise(label, method, best[k], [r.expanded for r in out[k]], ratios, turns, n,
                              {"options": options, "invalid_paths": invalid}))
        if not options:
            results[method] = solved
        if rival is not None and method == "astar" and not options:
            rows.append(pyastar_row(grid, scenarios, list(zip(rival_out, rival_best, strict=True))))
    return rows, results


def pyastar_rival(grid: GridMap):
    """``pyastar2d``'s compiled A* on ``grid`` as a function of a scenario (``None`` if the package
    is missing): the raw C++ call on weights flattened once, 8-connected."""
    try:
        import pyastar2d
    except ImportError:
        return None
    flat = np.ascontiguousarray(np.where(grid.blocked, np.inf, 1.0).astype(np.float32).ravel())
    h, w = grid.shape

    def solve(sc):
        return pyastar2d.astar.astar(flat, h, w, sc.start[1] * w + sc.start[0],
                                     sc.goal[1] * w + sc.goal[0], True, 0)

    return solve


def pyastar_row(grid: GridMap, scenarios: list, outputs: list) -> dict[str, Any]:
    """The pyastar2d row from its ``(path, time)`` per scenario."""
    times, ratios, turns = [], [], []
    cuts = 0
    for sc, (path, dt) in zip(scenarios, outputs, strict=True):
        times.append(dt)
        if path is None:
            continue
        cells = np.ascontiguousarray(path[:, ::-1], dtype=np.int64)       # (i, j) -> (x, y)
        if not validate_path(grid.blocked, cells, sc.start, sc.goal)[0]:
            cuts += 1
        ratios.append(path_length(cells) / sc.optimal_length if sc.optimal_length > 0 else 1.0)
        turns.append(count_turns(cells))
    return summarise(PYASTAR, "pyastar2d", times, [None] * len(times), ratios, turns,
                     len(scenarios), {"options": {"allow_diagonal": True}, "corner_cut_paths": cuts,
                                      "version": _version("pyastar2d")})


def optimality(grid: GridMap, scenarios: list) -> dict[str, Any]:
    """Max |length − optimal| of the exact planners over ``scenarios``."""
    out: dict[str, Any] = {"scenarios": len(scenarios)}
    for method in ("astar", "bidirectional_astar"):
        fn = get_planner(method)
        err = 0.0
        failed = 0
        for sc in scenarios:
            r = fn(grid, sc.start, sc.goal)
            if not r.success:
                failed += 1
                continue
            err = max(err, abs(r.length - sc.optimal_length))
        out[method] = {"max_abs_error": err, "failed": failed}
    return out


def smoothing_rows(grid: GridMap, scenarios: list, results: dict[str, dict[int, Any]]) -> list[dict]:
    """Smoothed A* / BJA* length against Theta* on the same scenarios."""
    try:
        from planners.smoothing import smooth_path
    except ImportError:
        return []
    theta = results.get("theta_star", {})
    rows = []
    for method in ("astar", "bja_star"):
        if method not in results:
            continue
        ratios, times, turns = [], [], []
        for i, r in results[method].items():
            if i not in theta:
                continue
            out, dt = timed(lambda r=r: smooth_path(grid, r), 1)
            ratios.append(out.length / (theta[i].length * grid.resolution))
            times.append(dt)
            turns.append(out.stages["redundant_removed"].turns)
        if ratios:
            rows.append({
                "label": f"smoothed {method}", "method": method, "pairs": len(ratios),
                "median_length_vs_theta": statistics.median(ratios),
                "max_length_vs_theta": max(ratios),
                "within_2pct": sum(x <= 1.02 for x in ratios) / len(ratios),
                "median_smoothing_ms": statistics.median(times) * 1e3,
                "median_turns_after_removal": float(statistics.median(turns)),
            })
    return rows


def builtin_queries(name: str, pairs: int = BUILTIN_PAIRS, seed: int = BUILTIN_SEED):
    """A built-in map, its default endpoints and ``pairs`` random free pairs joined by a path."""
    from planners.maps import builtin_endpoints, builtin_map
    from planners.search.reachability import reachable

    grid = builtin_map(name)
    rng = np.random.default_rng(seed)
    free = np.argwhere(~grid.blocked)
    queries = [builtin_endpoints(name)]
    while len(queries) < pairs + 1:
        a, b = free[rng.integers(len(free), size=2)]
        s, g = (int(a[1]), int(a[0])), (int(b[1]), int(b[0]))
        if s != g and reachable(grid, s, g):
            queries.append((s, g))
    return grid, queries


def builtin_rows(variants: list, repeat: int, pairs: int = BUILTIN_PAIRS,
                 seed: int = BUILTIN_SEED) -> list[dict[str, Any]]:
    """Per built-in map and planner: length (cells) and turns from the default endpoints, and the
    medians over the default endpoints and the random pairs; time and expansions likewise."""
    from planners.maps import BUILTIN_MAPS

    out = []
    for name in BUILTIN_MAPS:
        grid, queries = builtin_queries(name, pairs, seed)
        fns = [get_planner(method) for _, method, _ in variants]
        rows = []
        for (label, method, options), fn in zip(variants, fns, strict=True):
            results, times = [], []
            for s, g in queries:
                r, dt = timed(lambda fn=fn, grid=grid, s=s, g=g, options=options: fn(grid, s, g, **options),
                              repeat)
                results.append(r)
                times.append(dt)
            ok = [r for r in results if r.success]
            rows.append({
                "label": label, "method": method, "options": options, "queries": len(queries),
                "solved": len(ok),
                "default_length": results[0].length if results[0].success else None,
                "default_turns": results[0].turns if results[0].success else None,
                "median_length": statistics.median(r.length for r in ok) if ok else None,
                "median_turns": float(statistics.median(r.turns for r in ok)) if ok else None,
                "median_expanded": float(statistics.median(r.expanded for r in ok)) if ok else None,
                "median_time_ms": statistics.median(times) * 1e3,
                "invalid_paths": sum(not validate_path(grid.blocked, r.path, s, g)[0]
                                     for r, (s, g) in zip(results, queries, strict=True) if r.success),
            })
        out.append({"map": name, "width": grid.width, "height": grid.height,
                    "start": list(queries[0][0]), "goal": list(queries[0][1]), "pairs": pairs,
                    "seed": seed, "rows": rows})
    return out


def walled_in_grid(size: int = 1000, density: float = 0.2, seed: int = 0) -> tuple[np.ndarray, tuple, tuple]:
    """A ``size``×``size`` grid of random obstacles whose goal cell is walled in by a ring, the
    start in the largest free region (so the search would flood most of the map)."""
    from scipy import ndimage

    rng = np.random.default_rng(seed)
    blocked = rng.random((size, size)) < density
    gx, gy = size - 10, size - 10
    blocked[gy - 2:gy + 3, gx - 2:gx + 3] = True
    blocked[gy - 1:gy + 2, gx - 1:gx + 2] = False          # a free pocket inside the ring
    labels, _ = ndimage.label(~blocked)
    big = np.bincount(labels.ravel())[1:].argmax() + 1
    ys, xs = np.nonzero(labels == big)
    k = int(np.argmin(xs + ys))
    return blocked, (int(xs[k]), int(ys[k])), (gx, gy)


def no_path_rows(variants: list, size: int = 1000) -> dict[str, Any]:
    """Every planner on :func:`walled_in_grid`: time to a failed result on a fresh copy of the grid
    (``cold_ms``, with the planner's per-grid set-up; the fastest of three copies) and on the same
    grid again (``warm_ms``)."""
    blocked, start, goal = walled_in_grid(size)
    rows = []
    for label, method, options in variants:
        fn = get_planner(method)
        cold = float("inf")
        for _ in range(3):                                # the fastest of three fresh copies
            grid = GridMap.from_array(blocked.copy())
            t0 = time.perf_counter()
            r = fn(grid, start, goal, **options)
            cold = min(cold, time.perf_counter() - t0)
        _, warm = timed(lambda fn=fn, grid=grid, options=options: fn(grid, start, goal, **options), 3)
        rows.append({"label": label, "method": method, "options": options, "success": r.success,
                     "reason": r.reason, "expanded": r.expanded, "cold_ms": cold * 1e3,
                     "warm_ms": warm * 1e3})
    return {"size": size, "start": list(start), "goal": list(goal), "rows": rows}


def _version(pkg: str) -> str | None:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(pkg)
    except PackageNotFoundError:
        return None


def warm_up(variants: list) -> None:
    """Compile every kernel once (numba caches to disk; this also loads the caches)."""
    grid = GridMap.from_array(np.zeros((8, 8), bool))
    for _, method, options in variants:
        get_planner(method)(grid, (0, 0), (7, 5), **options)
    get_planner("dijkstra")(grid, (0, 0), (7, 5), neighbourhood=24)
    try:
        from planners.smoothing import smooth_path

        smooth_path(grid, get_planner("astar")(grid, (0, 0), (7, 5)))
    except ImportError:
        pass


def run(per_map: int, optimality_per_map: int | None, repeat: int,
        names: list[str] | None = None) -> dict[str, Any]:
    variants = available_variants()
    warm_up(variants)
    maps = []
    for family, map_path, scen_path in map_suite(names):
        grid = GridMap.from_movingai(map_path)
        scenarios = load_scenarios(scen_path)
        chosen = longest(scenarios, per_map)
        t0 = time.perf_counter()
        rows, results = bench_map(grid, chosen, variants, repeat, pyastar_rival(grid))
        check = scenarios if optimality_per_map is None else longest(scenarios, optimality_per_map)
        entry = {
            "family": family, "map": map_path.stem, "width": grid.width, "height": grid.height,
            "scenario_file": scen_path.name, "scenarios_in_file": len(scenarios),
            "benchmarked": len(chosen), "rows": rows,
            "optimality": optimality(grid, check),
            "smoothing": smoothing_rows(grid, chosen, results),
        }
        maps.append(entry)
        print(f"{family}/{map_path.stem}: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    builtin = builtin_rows(variants, repeat)
    no_path = no_path_rows(variants)
    return {"meta": meta(per_map, optimality_per_map, repeat, variants), "maps": maps,
            "builtin": builtin, "no_path": no_path, "goals": goals(maps, builtin, no_path)}


def meta(per_map, optimality_per_map, repeat, variants) -> dict[str, Any]:
    return {
        "date_utc": time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime()),
        "python": platform.python_version(), "machine": platform.machine(),
        "processor": platform.processor(), "cpu_count": os.cpu_count(),
        "numpy": np.__version__, "numba": _version("numba"), "pyastar2d": _version("pyastar2d"),
        "longest_per_map": per_map,
        "optimality_scenarios_per_map": "all" if optimality_per_map is None else optimality_per_map,
        "repeat": repeat, "planners": [v[0] for v in variants],
    }


def _row(entry: dict, method: str, options: dict | None = None) -> dict | None:
    for r in entry["rows"]:
        if r["method"] == method and (options is None or r.get("options") == options):
            return r
    return None


def goals(maps: list[dict], builtin: list[dict] | None = None,
          no_path: dict | None = None) -> list[dict[str, Any]]:
    """Issue 10's measured goals (items 2–6), one entry per (goal, map): ``value``, ``target``,
    ``met`` (``value <= target``) and ``item``. Ratios are of medians over the benchmarked queries."""
    out: list[dict[str, Any]] = []

    def add(item: int, goal: str, name: str, value: float | None, target: float) -> None:
        if value is not None:
            out.append({"item": item, "goal": goal, "map": name, "value": float(value), "target": target,
                        "met": bool(value <= target + 1e-12)})

    def ratio(a: float | None, b: float | None) -> float | None:
        return None if a is None or b is None else (a / b if b else (0.0 if a == 0 else float("inf")))

    for e in maps:
        a, py, bja = _row(e, "astar", {}), _row(e, "pyastar2d"), _row(e, "bja_star", {})
        one, two = _row(e, "bja_star_1", {}), _row(e, "bja_star_2", {})
        if bja is None or a is None:
            continue
        name = e["map"]
        add(2, "BJA* turns ÷ A* turns", name, ratio(bja["median_turns"], a["median_turns"]), 0.6)
        add(2, "BJA* length ÷ optimal (median)", name, bja["median_length_ratio"], 1.0)
        if one:
            add(3, "BJA* length − BJA*-1 length (median ÷ optimal)", name,
                bja["median_length_ratio"] - one["median_length_ratio"], 0.0)
        if two:
            add(3, "BJA* length − BJA*-2 length (median ÷ optimal)", name,
                bja["median_length_ratio"] - two["median_length_ratio"], 0.0)
            add(4, "A* length − BJA*-2 length (median ÷ optimal; BJA*-2 is longer)", name,
                a["median_length_ratio"] - two["median_length_ratio"], 0.0)
        if one:
            add(4, "BJA*-1 length − A* length (median ÷ optimal; BJA*-1 is shorter)", name,
                one["median_length_ratio"] - a["median_length_ratio"], 0.0)
        if name in SPEED_MAPS:
            add(5, "BJA* time ÷ A* time", name, ratio(bja["median_time_ms"], a["median_time_ms"]), 1.0)
            if py:
                add(5, "BJA* time ÷ pyastar2d time", name, ratio(bja["median_time_ms"], py["median_time_ms"]),
                    1.0)
        if name in EXPANSION_MAPS:
            add(5, "BJA* expanded ÷ A* expanded", name, ratio(bja["median_expanded"], a["median_expanded"]),
                0.5)
        for sm in e["smoothing"]:
            if sm["method"] == "bja_star":
                add(0, "smoothed BJA* length ÷ Theta* (median)", name, sm["median_length_vs_theta"], 1.02)
    for b in builtin or []:
        rows = {r["method"]: r for r in b["rows"] if not r["options"]}
        a, bja, one, two = (rows.get(m) for m in ("astar", "bja_star", "bja_star_1", "bja_star_2"))
        if a is None or bja is None:
            continue
        name = b["map"]
        add(2, "BJA* turns ÷ A* turns (built-in, median)", name,
            ratio(bja["median_turns"], a["median_turns"]), 0.6)
        add(2, "BJA* length ÷ A* length (built-in, median)", name,
            ratio(bja["median_length"], a["median_length"]), 1.0)
        for part, r in (("BJA*-1", one), ("BJA*-2", two)):
            if r is None:
                continue
            add(3, f"BJA* length ÷ {part} length (built-in, default endpoints)", name,
                ratio(bja["default_length"], r["default_length"]), 1.0)
            add(3, f"BJA* length ÷ {part} length (built-in, median)", name,
                ratio(bja["median_length"], r["median_length"]), 1.0)
    if no_path is not None:
        rows = no_path["rows"]
        a = next((r for r in rows if r["method"] == "astar" and not r["options"]), None)
        for r in rows if a else []:
            size = f"{no_path['size']}x{no_path['size']}"
            add(6, f"'no path' time ÷ A*'s (fresh grid): {r['label']}", size,
                ratio(r["cold_ms"], a["cold_ms"]), 2.0)
    for e in maps:
        add(0, "A* max |length − optimal|, all scenarios", e["map"],
            e["optimality"]["astar"]["max_abs_error"], 1e-3)
    return out


# ------------------------------------------------------------------------------------ output
def _fmt(x: Any, spec: str) -> str:
    return "–" if x is None else format(x, spec)


def markdown(report: dict[str, Any], large_only: bool = False) -> str:
    """The report's Markdown tables; ``large_only`` keeps the per-planner and smoothing tables to
    the 256×256 and 512×512 maps."""
    lines = []
    m = report["meta"]
    lines.append(f"Measured {m['date_utc']} UTC, {m['cpu_count']} cores ({m['machine']}), "
                 f"numba {m['numba']}, pyastar2d {m['pyastar2d']}; "
                 f"{m['longest_per_map']} longest scenarios per map, min of {m['repeat']} runs per query.")
    lines.append("")
    lines.append("**Goals of issue 10** (items 2–6, measured in this run; item 0: standing checks):")
    lines.append("")
    lines.append("| item | goal | map | value | target | met |")
    lines.append("|---:|---|---|---:|---:|---|")
    shown = {e["map"] for e in report["maps"] if max(e["width"], e["height"]) >= LARGE}
    shown |= {b["map"] for b in report.get("builtin", [])}
    if report.get("no_path"):
        shown.add(f"{report['no_path']['size']}x{report['no_path']['size']}")
    for gl in report["goals"]:
        if large_only and (gl["goal"].startswith("A* max") or gl["map"] not in shown):
            continue
        lines.append(f"| {gl.get('item', '')} | {gl['goal']} | {gl['map']} | {gl['value']:.4g} | "
                     f"≤ {gl['target']:g} | {'yes' if gl['met'] else '**no**'} |")
    lines.append("")
    if report.get("builtin"):
        b0 = report["builtin"][0]
        lines.append(f"**Built-in maps** (default endpoints, and medians over them and {b0['pairs']} random "
                     f"free pairs per map, seed {b0['seed']}; length in cells):")
        lines.append("")
        lines.append("| map | planner | length (default) | turns (default) | median length | median turns "
                     "| median expanded |")
        lines.append("|---|---|---:|---:|---:|---:|---:|")
        for b in report["builtin"]:
            for r in b["rows"]:
                lines.append(f"| {b['map']} | {r['label']} | {_fmt(r['default_length'], '.3f')} | "
                             f"{_fmt(r['default_turns'], 'd')} | {_fmt(r['median_length'], '.3f')} | "
                             f"{_fmt(r['median_turns'], '.1f')} | {_fmt(r['median_expanded'], '.0f')} |")
        lines.append("")
    if report.get("no_path"):
        npth = report["no_path"]
        lines.append(f"**No path** ({npth['size']}×{npth['size']}, goal walled in; cold = first query on a "
                     "fresh copy of the grid, warm = the same query again):")
        lines.append("")
        lines.append("| planner | cold (ms) | warm (ms) | expanded | reason |")
        lines.append("|---|---:|---:|---:|---|")
        for r in npth["rows"]:
            lines.append(f"| {r['label']} | {r['cold_ms']:.2f} | {r['warm_ms']:.3f} | {r['expanded']} | "
                         f"{r['reason']} |")
        lines.append("")
    lines.append("**Exact A* vs pyastar2d** (median ms per query, every planner timed in turn per "
                 "query; pyastar2d cuts corners and prices diagonals at 1, an easier problem):")
    lines.append("")
    lines.append("| map | size | A* (ms) | pyastar2d (ms) | ratio | A* expanded "
                 "| pyastar2d corner-cut paths |")
    lines.append("|---|---|---:|---:|---:|---:|---:|")
    for e in report["maps"]:
        a, p = _row(e, "astar", {}), _row(e, "pyastar2d")
        if not a or not p:
            continue
        lines.append(f"| {e['family']}/{e['map']} | {e['width']}×{e['height']} | {a['median_time_ms']:.2f} | "
                     f"{p['median_time_ms']:.2f} | {a['median_time_ms'] / p['median_time_ms']:.2f} | "
                     f"{a['median_expanded']:.0f} | {p['corner_cut_paths']}/{p['queries']} |")
    lines.append("")
    lines.append("**Every planner** (medians over the benchmarked scenarios; length ÷ Moving AI optimal "
                 "octile length):")
    lines.append("")
    lines.append("| map | planner | time (ms) | expanded | length ÷ optimal | turns | solved |")
    lines.append("|---|---|---:|---:|---:|---:|---:|")
    big = [e for e in report["maps"] if not large_only or max(e["width"], e["height"]) >= LARGE]
    for e in big:
        for r in e["rows"]:
            lines.append(f"| {e['map']} | {r['label']} | {_fmt(r['median_time_ms'], '.2f')} | "
                         f"{_fmt(r['median_expanded'], '.0f')} | {_fmt(r['median_length_ratio'], '.4f')} | "
                         f"{_fmt(r['median_turns'], '.0f')} | {r['solved']}/{r['queries']} |")
    lines.append("")
    lines.append("**Optimality** (|length − Moving AI optimal| over the scenarios checked):")
    lines.append("")
    lines.append("| map | scenarios | A* max error | BA* max error |")
    lines.append("|---|---:|---:|---:|")
    for e in report["maps"]:
        o = e["optimality"]
        lines.append(f"| {e['map']} | {o['scenarios']} | {o['astar']['max_abs_error']:.1e} | "
                     f"{o['bidirectional_astar']['max_abs_error']:.1e} |")
    if any(e["smoothing"] for e in report["maps"]):
        lines.append("")
        lines.append("**Smoothed paths vs Theta*** (`smooth_path`, no clearance; length ÷ Theta* length):")
        lines.append("")
        lines.append("| map | path | median | max | within 2 % | smoothing (ms) |")
        lines.append("|---|---|---:|---:|---:|---:|")
        for e in big:
            for s in e["smoothing"]:
                lines.append(f"| {e['map']} | {s['label']} | {s['median_length_vs_theta']:.4f} | "
                             f"{s['max_length_vs_theta']:.4f} | {100 * s['within_2pct']:.0f} % | "
                             f"{s['median_smoothing_ms']:.1f} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true",
                    help="development run: 10 longest scenarios per map, 50 for the optimality check")
    ap.add_argument("--per-map", type=int, default=None,
                    help=f"longest scenarios per map (default {REPORT_PER_MAP})")
    ap.add_argument("--repeat", type=int, default=None, help="runs per query, minimum kept (default 3)")
    ap.add_argument("--optimality-per-map", type=int, default=None, metavar="N",
                    help="check the exact planners on the N longest scenarios per map (default: all)")
    ap.add_argument("--maps", nargs="+", metavar="NAME",
                    help="only maps whose family/name contains one of these (e.g. street maze512)")
    ap.add_argument("--output", type=Path, default=None,
                    help="JSON output (default: planning.json in the output folder)")
    add_record_argument(ap)
    ap.add_argument("--render", type=Path, metavar="JSON",
                    help="print the tables of an earlier run's JSON instead of running")
    ap.add_argument("--large-only", action="store_true",
                    help="per-planner tables for the 256x256 and 512x512 maps only (the large maps)")
    args = ap.parse_args(argv)
    if args.render is not None:
        print(markdown(json.loads(args.render.read_text()), args.large_only))
        return 0
    per_map = args.per_map or (10 if args.quick else REPORT_PER_MAP)
    repeat = args.repeat or (1 if args.quick else 3)
    if per_map < 1 or repeat < 1:
        raise ValueError("--per-map and --repeat must be >= 1")
    out = output_path("planning.json", args.record, args.quick, args.output)
    check = args.optimality_per_map if args.optimality_per_map is not None else (50 if args.quick else None)
    if check is not None and check < 1:
        raise ValueError("--optimality-per-map must be >= 1")
    report = run(per_map, check, repeat, args.maps)
    write_json(out, report)
    print(markdown(report, args.large_only))
    print(f"\nwrote {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
