"""The paper's evaluation figures as PNG (matplotlib, Agg backend, imported on use).

* :func:`plot_trajectory` — the map, the reference path(s), the driven trajectory and the movers'
  tracks (paper Figs. 16–18, panels a).
* :func:`plot_profiles` — speed, angular velocity and heading over time for one or several
  policies on the same episode (Figs. 16–19, the speed/attitude panels).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_trajectory(trace: Any, path: str | Path, title: str = "") -> Path:
    """Map (blocked cells dark), the env's reference path, the planner's reference path, the driven
    trajectory (coloured by speed) and the movers' positions over time (faint dots)."""
    plt = _plt()
    grid = trace.grid
    w, h = grid.extent
    fig, ax = plt.subplots(figsize=(max(4.0, min(12.0, 0.5 * w)), max(3.0, min(10.0, 0.5 * h)) + 0.6))
    ax.imshow(grid.blocked, cmap="Greys", origin="upper", extent=(0, w, h, 0), vmin=0, vmax=1.4,
              interpolation="nearest")
    for k, pos in enumerate(trace.movers[::3]):
        if len(pos):
            ax.scatter(pos[:, 0], pos[:, 1], s=3, color="tab:orange",
                       alpha=0.15 + 0.5 * k / max(1, len(trace.movers) // 3), lw=0)
    ref = np.asarray(trace.reference_path)
    if len(ref):
        ax.plot(ref[:, 0], ref[:, 1], "--", color="tab:blue", lw=1.0, label="env reference path")
    if trace.planner_path is not None and len(trace.planner_path):
        pp = trace.planner_path
        ax.plot(pp[:, 0], pp[:, 1], "-", color="tab:green", lw=1.0, alpha=0.8, label="planner reference")
    st = trace.states
    sc = ax.scatter(st[:, 0], st[:, 1], c=st[:, 3], s=4, cmap="viridis", label="driven (colour = speed)")
    ax.plot(st[0, 0], st[0, 1], "o", color="tab:red", label="start")
    ax.plot(trace.goal[0], trace.goal[1], "*", color="tab:red", ms=12, label="goal")
    fig.colorbar(sc, ax=ax, label="speed (m/s)", shrink=0.8)
    ax.set_xlim(0, w)
    ax.set_ylim(h, 0)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title)
    ax.legend(loc="best", fontsize=7)
    return _save(fig, path)


def plot_profiles(traces: dict[str, Any], path: str | Path, title: str = "") -> Path:
    """Speed, angular velocity (yaw rate) and heading against time, one line per policy."""
    plt = _plt()
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for name, tr in traces.items():
        t = tr.times
        st = tr.states
        dt = float(t[1] - t[0]) if len(t) > 1 else 0.1
        omega = np.diff(np.unwrap(st[:, 2])) / dt
        axes[0].plot(t, st[:, 3], label=name)
        axes[1].plot(t[1:], omega, label=name)
        axes[2].plot(t, np.degrees(st[:, 2]), label=name)
    axes[0].set_ylabel("speed (m/s)")
    axes[1].set_ylabel("angular velocity (rad/s)")
    axes[2].set_ylabel("heading (deg)")
    axes[2].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[0].set_title(title)
    return _save(fig, path)


def _save(fig: Any, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path
