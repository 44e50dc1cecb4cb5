"""The one result type every global planner returns."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planners.geometry import count_turns, path_length


@dataclass
class PlanResult:
    """Outcome of a global search.

    ``path`` is an ``(N, 2)`` int64 array of ``(x, y)`` cells, start first and goal last (empty
    on failure); ``length`` is in cells (multiply by the grid's resolution for metres); ``turns``
    counts direction changes of the polyline; ``expanded``/``generated`` count nodes popped from /
    pushed onto the open lists; ``time_s`` is wall time of the search; ``reason`` says why a search
    failed (``"ok"`` on success); ``info`` carries planner-specific extras (jump points, meeting
    node, ...).
    """

    success: bool
    path: np.ndarray
    expanded: int = 0
    generated: int = 0
    time_s: float = 0.0
    reason: str = "ok"
    method: str = ""
    info: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        p = np.asarray(self.path, dtype=np.int64)
        self.path = p.reshape(-1, 2) if p.size else np.empty((0, 2), dtype=np.int64)

    @property
    def length(self) -> float:
        return float(path_length(self.path)) if self.success else float("inf")

    @property
    def turns(self) -> int:
        return count_turns(self.path) if self.success else 0

    def world_path(self, resolution: float = 1.0) -> np.ndarray:
        """Cell centres of the path in metres."""
        return (self.path.astype(np.float64) + 0.5) * resolution

    @classmethod
    def failure(cls, reason: str, method: str = "", **kw: Any) -> PlanResult:
        return cls(False, np.empty((0, 2), dtype=np.int64), reason=reason, method=method, **kw)

    def __repr__(self) -> str:
        if not self.success:
            return f"PlanResult({self.method}: failed, {self.reason!r}, expanded={self.expanded})"
        return (
            f"PlanResult({self.method}: length={self.length:.3f}, turns={self.turns}, "
            f"nodes={len(self.path)}, expanded={self.expanded}, time={self.time_s * 1e3:.2f} ms)"
        )
