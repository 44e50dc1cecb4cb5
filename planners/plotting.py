"""Matplotlib figures of paths over a grid map (the paper's Figs. 8-11 and 13-14).

matplotlib is imported inside the functions, so importing this module is cheap and the rest of
:mod:`planners` never needs it. Everything is drawn in world metres with the map's convention
(y grows down the page, row 0 at the top, as the map file is printed).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from planners.grid import GridMap

#: colour per stage of the post-processing figure
STAGE_STYLE = {
    "planner": dict(color="tab:blue", lw=1.2, ls="-", marker="."),
    "key_nodes": dict(color="tab:orange", lw=1.2, ls="--", marker="o", ms=4),
    "redundant_removed": dict(color="tab:green", lw=1.5, ls="-", marker="s", ms=4),
    "bezier": dict(color="tab:red", lw=2.0, ls="-"),
}


def draw_map(ax: Any, grid: GridMap, start: tuple[int, int] | None = None,
             goal: tuple[int, int] | None = None, grid_lines: bool | None = None) -> None:
    """Blocked cells in dark grey on white, optional cell lines (default: maps up to 64 cells),
    start (green circle) and goal (red star)."""
    wm, hm = grid.extent
    ax.imshow(grid.blocked, cmap="Greys", vmin=0, vmax=1.4, extent=(0, wm, hm, 0),
              interpolation="nearest", origin="upper")
    if grid_lines is None:
        grid_lines = max(grid.shape) <= 64
    if grid_lines:
        from matplotlib.collections import LineCollection

        r = grid.resolution
        xs, ys = np.arange(grid.width + 1) * r, np.arange(grid.height + 1) * r
        segs = [[(x, 0), (x, hm)] for x in xs] + [[(0, y), (wm, y)] for y in ys]
        ax.add_collection(LineCollection(segs, colors="0.85", linewidths=0.4, zorder=0.5))
    marks = ((start, dict(marker="o", color="tab:green")), (goal, dict(marker="*", color="tab:red")))
    for cell, style in marks:
        if cell is not None:
            p = grid.cell_to_world(np.asarray(cell))
            ax.plot(p[0], p[1], ms=10, ls="none", zorder=5, mec="k", **style)
    ax.set_xlim(0, wm)
    ax.set_ylim(hm, 0)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def _world(grid: GridMap, pts: np.ndarray) -> np.ndarray:
    pts = np.asarray(pts)
    return grid.cell_to_world(pts) if np.issubdtype(pts.dtype, np.integer) else pts


def plot_paths(grid: GridMap, paths: dict[str, np.ndarray], start: tuple[int, int] | None = None,
               goal: tuple[int, int] | None = None, ax: Any = None, title: str | None = None) -> Any:
    """All ``paths`` (label → integer cells or world points) over the map on one axes."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(6, 6))
    draw_map(ax, grid, start, goal)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, (label, pts) in enumerate(paths.items()):
        w = _world(grid, pts)
        ax.plot(w[:, 0], w[:, 1], lw=1.8, color=colours[k % len(colours)], label=label)
    if paths:
        ax.legend(loc="best", fontsize=8, framealpha=0.85)
    ax.set_title(title or grid.name)
    return ax


def plot_comparison(comparison: Any, ncols: int = 4, figsize_per: float = 3.6) -> Any:
    """One panel per successful planner row of a :class:`planners.tables.PlannerComparison` (Figs. 8, 9,
    11), titled with length and turns, then Table 2's stages in a last panel (Fig. 10)."""
    import matplotlib.pyplot as plt

    from planners.maps import BUILTIN_MAPS, builtin_map

    grid = getattr(comparison, "grid", None)
    if grid is None:
        if comparison.map_name not in BUILTIN_MAPS:
            raise ValueError("plot_comparison needs comparison.grid for a map that is not built in")
        grid = builtin_map(comparison.map_name, comparison.resolution)
    rows = [r for r in comparison.rows if r.status == "ok"]
    n = len(rows) + (comparison.postprocessing is not None)
    ncols = max(1, min(ncols, n))
    nrows = max(1, int(np.ceil(n / ncols)))
    fig, axes = plt.subplots(nrows, ncols, figsize=(figsize_per * ncols, figsize_per * nrows), squeeze=False)
    flat = axes.ravel()
    for ax, r in zip(flat, rows, strict=False):
        plot_paths(grid, {r.label: r.path}, comparison.start, comparison.goal, ax=ax,
                   title=f"{r.label}: {r.length_m:.2f} m, {r.turns} turns")
        ax.get_legend().remove()
    if comparison.postprocessing is not None:
        plot_smoothing(grid, comparison.postprocessing, comparison.start, comparison.goal, ax=flat[len(rows)])
    for ax in flat[n:]:
        ax.axis("off")
    fig.tight_layout()
    return fig


def plot_smoothing(grid: GridMap, result: Any, start: tuple[int, int] | None = None,
                   goal: tuple[int, int] | None = None, ax: Any = None,
                   stages: tuple[str, ...] = ("planner", "redundant_removed", "bezier")) -> Any:
    """Post-processing stages of a :class:`planners.smoothing.SmoothingResult` over the map
    (Fig. 10), with corners left sharp marked by crosses."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(6, 6))
    draw_map(ax, grid, start, goal)
    for name in stages:
        st = result.stages[name]
        label = result.method if name == "planner" else st.label
        ax.plot(st.points[:, 0], st.points[:, 1], label=f"{label} ({st.length:.2f} m)", **STAGE_STYLE[name])
    sharp = np.array([c.vertex for c in result.sharp_corners]).reshape(-1, 2)
    if len(sharp):
        ax.plot(sharp[:, 0], sharp[:, 1], "kx", ms=9, mew=2, label="corner kept sharp")
    ax.legend(loc="lower right", fontsize=7, framealpha=0.85)
    ax.set_title(f"post-processing of {result.method}")
    return ax


#: colours of the search figure (the paper's Fig. 15b: blue from the start, yellow from the goal)
SEARCH_STYLE = {"forward": (0.25, 0.5, 1.0, 0.45), "backward": (1.0, 0.8, 0.1, 0.55)}


def _cells_overlay(grid: GridMap, cells: dict[str, np.ndarray]) -> np.ndarray:
    """An RGBA image of the grid with each named set of cells in its :data:`SEARCH_STYLE` colour
    (where both directions closed a cell, the backward colour is drawn over the forward one)."""
    rgba = np.zeros((grid.height, grid.width, 4))
    for name in ("forward", "backward"):
        c = cells.get(name)
        if c is not None and len(c):
            c = np.asarray(c, dtype=np.int64).reshape(-1, 2)
            rgba[c[:, 1], c[:, 0]] = SEARCH_STYLE[name]
    return rgba


def plot_search(grid: GridMap, result: Any, start: tuple[int, int], goal: tuple[int, int],
                ax: Any = None, title: str | None = None) -> Any:
    """One search over the map (the paper's Figs. 3, 4, 11, 15 and 18a): the nodes each direction
    closed (``info["expanded_forward"]`` / ``["expanded_backward"]``, from a planner run with
    ``record_expanded=True``), the line S→G, the jump points and their links, the meeting node M
    and the link where the two searches met, the search's own path (thin) and the final path."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(6, 6))
    draw_map(ax, grid, start, goal)
    info = result.info
    wm, hm = grid.extent
    fwd, bwd = info.get("expanded_forward"), info.get("expanded_backward")
    ax.imshow(_cells_overlay(grid, {"forward": fwd, "backward": bwd}), extent=(0, wm, hm, 0),
              interpolation="nearest", origin="upper", zorder=1)
    handles = []
    from matplotlib.patches import Patch

    if fwd is not None:
        handles.append(Patch(color=SEARCH_STYLE["forward"], label=f"closed from S ({len(fwd)})"))
    if bwd is not None and len(bwd):
        handles.append(Patch(color=SEARCH_STYLE["backward"], label=f"closed from G ({len(bwd)})"))
    line = grid.cell_to_world(np.array([start, goal]))
    ax.plot(line[:, 0], line[:, 1], ls=":", color="0.35", lw=1, zorder=2)
    links = np.asarray(info.get("jump_links", np.empty((0, 4))), dtype=np.int64).reshape(-1, 4)
    for x0, y0, x1, y1 in links:
        seg = grid.cell_to_world(np.array([[x0, y0], [x1, y1]]))
        ax.plot(seg[:, 0], seg[:, 1], ls="--", color="tab:orange", lw=1, zorder=3)
    jumps = np.asarray(info.get("jump_points", np.empty((0, 2))), dtype=np.int64).reshape(-1, 2)
    if len(jumps):
        jw = grid.cell_to_world(jumps)
        handles.append(ax.plot(jw[:, 0], jw[:, 1], "o", color="tab:orange", mec="k", ms=7, zorder=6,
                               label=f"jump points ({len(jumps)})")[0])
    if info.get("meeting_node") is not None:
        mw = grid.cell_to_world(np.asarray(info["meeting_node"]))
        handles.append(ax.plot(mw[0], mw[1], "s", color="magenta", mec="k", ms=9, zorder=6,
                               label="meeting node M")[0])
    if info.get("meet") is not None and bwd is not None and len(bwd):
        mt = grid.cell_to_world(np.asarray(info["meet"], dtype=np.int64).reshape(-1, 2))
        handles.append(ax.plot(mt[:, 0], mt[:, 1], "-X", color="purple", ms=9, lw=2, zorder=7,
                               label="where the searches met")[0])
    searched = info.get("search_path")
    if searched is not None:
        sw = grid.cell_to_world(np.asarray(searched))
        handles.append(ax.plot(sw[:, 0], sw[:, 1], "-", color="tab:blue", lw=1, zorder=4,
                               label=f"search path ({len(searched)} nodes)")[0])
    if result.success:
        pw = grid.cell_to_world(result.path)
        label = f"path: {result.length * grid.resolution:.2f} m, {result.turns} turns"
        handles.append(ax.plot(pw[:, 0], pw[:, 1], "-o", color="tab:red", lw=2, ms=3, zorder=5,
                               label=label)[0])
    ax.legend(handles=handles, loc="best", fontsize=7, framealpha=0.85)
    ax.set_title(title or f"{result.method}: {result.expanded} nodes expanded")
    return ax


def plot_searches(grid: GridMap, start: tuple[int, int], goal: tuple[int, int],
                  methods: tuple[str, ...] = ("astar", "bja_star"), figsize_per: float = 5.5,
                  **options: Any) -> Any:
    """The searches of ``methods`` (default A* and BJA*) side by side, each run once with
    ``record_expanded=True`` (:func:`plot_search` per panel); ``options`` go to every planner."""
    import matplotlib.pyplot as plt

    from planners.api import plan

    fig, axes = plt.subplots(1, len(methods), figsize=(figsize_per * len(methods), figsize_per),
                             squeeze=False)
    for ax, method in zip(axes[0], methods, strict=True):
        r = plan(grid, start, goal, method=method, record_expanded=True, **options)
        plot_search(grid, r, start, goal, ax=ax)
    fig.tight_layout()
    return fig


def save_figure(fig: Any, path: str | Path, dpi: int = 120) -> Path:
    """Save with the Agg backend's defaults; the parent directory must exist."""
    import matplotlib.pyplot as plt

    path = Path(path)
    if not path.parent.exists():
        raise ValueError(f"cannot save figure {path}: directory {path.parent} does not exist")
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
