"""The paper's tables as one call (Tables 1-5 of Xin et al., Sensors 2025).

:func:`compare_planners` runs every global planner on one map and start/goal and returns a
:class:`PlannerComparison`: rows with path length (m), planning time, turns and nodes expanded — the
columns of the paper's Tables 1, 3 and 5 — plus Table 2 (the post-processing stages of BJA*,
from :func:`planners.smoothing.smooth_path`). Times exclude numba compilation (one warm-up run)
and are the median of several repeats. A method that is not available in this build (its module
does not import) is reported as such in its row instead of stopping the comparison.

:func:`length_statistics` is the Table 4 layout: best / mean / std of path length over many
start-goal pairs (the paper's 50 runs), here also divided by the optimal octile length.
"""

from __future__ import annotations

import csv
import io
import json
import statistics
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planners.grid import GridMap

#: (label, method, options): the rows of the paper's tables, in the paper's order.
PAPER_METHODS: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("A* (octile)", "astar", {}),
    ("A* (Manhattan)", "astar", {"heuristic": "manhattan"}),
    ("Floyd-A*", "floyd_astar", {}),
    ("BA*", "bidirectional_astar", {}),
    ("BJA*-1", "bja_star_1", {}),
    ("BJA*-2", "bja_star_2", {}),
    ("BJA*", "bja_star", {}),
    ("Theta*", "theta_star", {}),
)

#: short keys (for the command line) -> rows of PAPER_METHODS
METHOD_KEYS: dict[str, tuple[str, str, dict[str, Any]]] = {
    "astar": PAPER_METHODS[0], "astar_manhattan": PAPER_METHODS[1], "floyd_astar": PAPER_METHODS[2],
    "bidirectional_astar": PAPER_METHODS[3], "bja_star_1": PAPER_METHODS[4],
    "bja_star_2": PAPER_METHODS[5], "bja_star": PAPER_METHODS[6], "theta_star": PAPER_METHODS[7],
}

#: which rows and columns each of the paper's tables shows
LAYOUTS: dict[str, tuple[str, tuple[str, ...], tuple[str, ...]]] = {
    "table1": ("Table 1: path length, traversal time and turns",
               ("A* (Manhattan)", "A* (octile)", "Floyd-A*", "BA*", "BJA*"),
               ("length", "time", "turns")),
    "table3": ("Table 3: ablation of BJA*",
               ("A* (Manhattan)", "A* (octile)", "Floyd-A*", "BJA*-1", "BJA*-2", "BJA*"),
               ("length", "time", "turns")),
    "table5": ("Table 5: path length, nodes traversed and turns",
               ("A* (Manhattan)", "A* (octile)", "BJA*"),
               ("length", "nodes", "turns")),
    "all": ("Tables 1, 3 and 5: every planner", (), ("length", "time", "turns", "nodes", "generated")),
}
COLUMN_HEADERS = {"length": "Length (m)", "time": "Time (ms)", "turns": "Turns",
                  "nodes": "Nodes expanded", "generated": "Nodes generated"}


def format_rows(title: str, header: list[str], rows: list[list[str]]) -> str:
    """Aligned plain-text table: first column left-aligned, the others right-aligned."""
    widths = [max(len(str(r[k])) for r in [header, *rows]) for k in range(len(header))]

    def line(r: list[str]) -> str:
        rest = [str(x).rjust(w) for x, w in zip(r[1:], widths[1:], strict=True)]
        cells = [str(r[0]).ljust(widths[0]), *rest]
        return "  ".join(cells)

    rule = "-" * len(line(header))
    return "\n".join([title, rule, line(header), rule, *[line(r) for r in rows], rule])


@dataclass
class Row:
    """One planner's result on the comparison's map (``status``: ``ok``, ``failed``, ``unavailable``)."""

    label: str
    method: str
    options: dict[str, Any]
    status: str
    length_m: float = float("nan")
    time_s: float = float("nan")
    turns: int = 0
    expanded: int = 0
    generated: int = 0
    reason: str = ""
    path: np.ndarray | None = None
    times_s: list[float] = field(default_factory=list)

    def value(self, column: str) -> str:
        if self.status != "ok":
            return "-"
        return {"length": f"{self.length_m:.3f}", "time": f"{self.time_s * 1e3:.3f}",
                "turns": str(self.turns), "nodes": str(self.expanded),
                "generated": str(self.generated)}[column]

    def to_dict(self, with_path: bool = False) -> dict[str, Any]:
        out = {"label": self.label, "method": self.method, "options": self.options,
               "status": self.status, "length_m": _num(self.length_m), "time_s": _num(self.time_s),
               "turns": self.turns, "expanded": self.expanded, "generated": self.generated,
               "reason": self.reason, "repeats_s": self.times_s}
        if with_path and self.path is not None:
            out["path"] = self.path.tolist()
        return out


def _num(x: float) -> float | None:
    return None if not np.isfinite(x) else float(x)


@dataclass
class PlannerComparison:
    """Rows of every planner on one map, plus Table 2 (``postprocessing``) when computed."""

    map_name: str
    shape: tuple[int, int]
    resolution: float
    start: tuple[int, int]
    goal: tuple[int, int]
    rows: list[Row]
    postprocessing: Any = None  # SmoothingResult | None
    repeats: int = 1
    grid: GridMap | None = field(default=None, repr=False)

    def row(self, label: str) -> Row:
        for r in self.rows:
            if r.label == label:
                return r
        raise KeyError(f"no row {label!r}; rows are {[r.label for r in self.rows]}")

    def table(self, layout: str = "all") -> str:
        """Aligned text in one of the paper's layouts: ``table1``, ``table3``, ``table5`` or ``all``."""
        if layout == "table2":
            if self.postprocessing is None:
                raise ValueError("Table 2 was not computed (compare_planners(..., postprocess=None))")
            return self.postprocessing.table()
        if layout not in LAYOUTS:
            raise ValueError(f"unknown table layout {layout!r}; choose one of {sorted(LAYOUTS) + ['table2']}")
        title, labels, columns = LAYOUTS[layout]
        rows = self.rows if not labels else [r for r in self.rows if r.label in labels]
        header = ["Algorithm", *(COLUMN_HEADERS[c] for c in columns), "Status"]
        body = [[r.label, *(r.value(c) for c in columns), r.status] for r in rows]
        w, h = self.shape[1], self.shape[0]
        title = (f"{title} — map {self.map_name} ({w}x{h}, {self.resolution:g} m/cell), "
                 f"start {self.start}, goal {self.goal}, median of {self.repeats}")
        notes = [f"  {r.label}: {r.reason}" for r in rows if r.status != "ok"]
        return format_rows(title, header, body) + ("\n" + "\n".join(notes) if notes else "")

    def __str__(self) -> str:
        parts = [self.table("all")]
        if self.postprocessing is not None:
            parts.append(self.table("table2"))
        return "\n\n".join(parts)

    def to_dict(self, with_paths: bool = False) -> dict[str, Any]:
        return {
            "map": self.map_name, "width": self.shape[1], "height": self.shape[0],
            "resolution": self.resolution, "start": list(self.start), "goal": list(self.goal),
            "repeats": self.repeats,
            "rows": [r.to_dict(with_paths) for r in self.rows],
            "postprocessing": None if self.postprocessing is None
            else self.postprocessing.to_dict(with_paths),
        }

    def to_json(self, with_paths: bool = False, indent: int = 2) -> str:
        return json.dumps(self.to_dict(with_paths), indent=indent)

    def to_csv(self) -> str:
        """One line per planner row, then one per Table 2 stage (``table`` column tells which)."""
        buf = io.StringIO()
        fields = ["table", "map", "algorithm", "method", "status", "length_m", "time_s", "turns",
                  "expanded", "generated", "points", "reason"]
        wr = csv.DictWriter(buf, fieldnames=fields, lineterminator="\n")
        wr.writeheader()
        for r in self.rows:
            wr.writerow({"table": "planners", "map": self.map_name, "algorithm": r.label,
                         "method": r.method, "status": r.status, "length_m": _num(r.length_m),
                         "time_s": _num(r.time_s), "turns": r.turns, "expanded": r.expanded,
                         "generated": r.generated, "points": "" if r.path is None else len(r.path),
                         "reason": r.reason})
        if self.postprocessing is not None:
            for st in self.postprocessing.stages.values():
                wr.writerow({"table": "table2", "map": self.map_name, "algorithm": st.label,
                             "method": self.postprocessing.method, "status": "ok",
                             "length_m": st.length, "time_s": st.time_s, "turns": st.turns,
                             "points": len(st.points)})
        return buf.getvalue()


def _timed_plan(grid: GridMap, start, goal, method: str, options: dict[str, Any], repeats: int,
                warmup: bool):
    from planners.api import plan

    if warmup:
        plan(grid, start, goal, method=method, **options)  # numba compilation, caches
    times, result = [], None
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        result = plan(grid, start, goal, method=method, **options)
        wall = time.perf_counter() - t0
        times.append(result.time_s if result.time_s > 0 else wall)
    return result, times


def run_method(grid: GridMap, start, goal, label: str, method: str, options: dict[str, Any],
               repeats: int = 5, warmup: bool = True) -> Row:
    """One row: plan with ``method`` (warm-up, then the median of ``repeats`` runs)."""
    from planners.api import get_planner

    try:
        get_planner(method)
    except (ImportError, AttributeError) as exc:  # another part of the project not in this build
        return Row(label, method, options, "unavailable", reason=f"{type(exc).__name__}: {exc}")
    result, times = _timed_plan(grid, start, goal, method, options, repeats, warmup)
    if not result.success:
        return Row(label, method, options, "failed", reason=result.reason, expanded=result.expanded,
                   generated=result.generated, time_s=statistics.median(times), times_s=times)
    return Row(label, method, options, "ok", length_m=result.length * grid.resolution,
               time_s=statistics.median(times), turns=result.turns, expanded=result.expanded,
               generated=result.generated, path=result.path, times_s=times)


def compare_planners(
    grid: GridMap,
    start: tuple[int, int],
    goal: tuple[int, int],
    methods: tuple[tuple[str, str, dict[str, Any]], ...] | None = None,
    repeats: int = 5,
    warmup: bool = True,
    postprocess: str | None = "BJA*",
    clearance: float = 0.0,
    max_curvature: float | None = None,
    **smooth_options: Any,
) -> PlannerComparison:
    """Run each planner of ``methods`` (default :data:`PAPER_METHODS`) and post-process the row
    labelled ``postprocess`` (Table 2; falls back to the octile A* row when that planner is
    unavailable or failed; ``None`` skips it).

    Start and goal are validated first (``ValueError`` naming the cell).
    """
    start = grid.check_cell(start, "start")
    goal = grid.check_cell(goal, "goal")
    if repeats < 1:
        raise ValueError(f"repeats must be >= 1, got {repeats}")
    methods = PAPER_METHODS if methods is None else methods
    rows = [run_method(grid, start, goal, lab, m, dict(opt), repeats, warmup) for lab, m, opt in methods]
    post = None
    if postprocess is not None:
        from planners.result import PlanResult
        from planners.smoothing import smooth_path

        ok = {r.label: r for r in rows if r.status == "ok"}
        src = ok.get(postprocess) or ok.get("A* (octile)") or next(iter(ok.values()), None)
        if src is not None:
            res = PlanResult(True, src.path, src.expanded, src.generated, src.time_s, method=src.label)
            runs = [smooth_path(grid, res, clearance, max_curvature, **smooth_options)
                    for _ in range(repeats + int(warmup))][int(warmup):]
            post = sorted(runs, key=lambda r: r.time_s)[len(runs) // 2]  # the median run
    return PlannerComparison(grid.name, grid.shape, float(grid.resolution), start, goal, rows, post, repeats,
                             grid)


def length_statistics(
    grid: GridMap,
    pairs: list[tuple[tuple[int, int], tuple[int, int], float]],
    methods: tuple[tuple[str, str, dict[str, Any]], ...] | None = None,
) -> list[dict[str, Any]]:
    """The paper's Table 4 layout over many ``(start, goal, optimal_length)`` pairs: per method the
    best, mean and std of path length (m) and of length ÷ optimal, success count and median time.
    """
    from planners.api import get_planner, plan

    methods = PAPER_METHODS if methods is None else methods
    out = []
    for label, method, options in methods:
        try:
            get_planner(method)
        except ImportError as exc:
            out.append({"label": label, "status": "unavailable", "reason": str(exc)})
            continue
        if pairs:
            plan(grid, pairs[0][0], pairs[0][1], method=method, **options)  # warm-up
        lengths, ratios, times, fails = [], [], [], 0
        for s, g, opt in pairs:
            r = plan(grid, s, g, method=method, **options)
            if not r.success:
                fails += 1
                continue
            lengths.append(r.length * grid.resolution)
            ratios.append(r.length / opt if opt > 0 else 1.0)
            times.append(r.time_s)
        arr, rat = np.array(lengths), np.array(ratios)
        out.append({
            "label": label, "status": "ok", "n": len(pairs), "failed": fails,
            "best_m": float(arr.min()) if len(arr) else None,
            "mean_m": float(arr.mean()) if len(arr) else None,
            "std_m": float(arr.std()) if len(arr) else None,
            "mean_ratio": float(rat.mean()) if len(rat) else None,
            "std_ratio": float(rat.std()) if len(rat) else None,
            "median_time_s": float(np.median(times)) if times else None,
        })
    return out


def format_statistics(stats: list[dict[str, Any]], title: str = "Table 4: path length statistics") -> str:
    """Aligned text of :func:`length_statistics`."""
    header = ["Algorithm", "Best (m)", "Mean (m)", "Std (m)", "Mean / optimal", "Std / optimal",
              "Median time (ms)", "Failed", "Status"]
    rows, notes = [], []
    for s in stats:
        if s["status"] != "ok" or s["mean_m"] is None:
            rows.append([s["label"], "-", "-", "-", "-", "-", "-", str(s.get("failed", "-")), s["status"]])
            notes.append(f"  {s['label']}: {s.get('reason', 'every query failed')}")
            continue
        rows.append([s["label"], f"{s['best_m']:.3f}", f"{s['mean_m']:.3f}", f"{s['std_m']:.3f}",
                     f"{s['mean_ratio']:.4f}", f"{s['std_ratio']:.4f}",
                     f"{s['median_time_s'] * 1e3:.3f}", str(s["failed"]), "ok"])
    return format_rows(title, header, rows) + ("\n" + "\n".join(notes) if notes else "")
