"""The reference path the car tracks: a world polyline with its arc lengths."""

from __future__ import annotations

import numpy as np

from planners.geometry import arc_lengths, point_at, points_at, project_onto_polyline


class ReferencePath:
    """A polyline ``(N, 2)`` in metres (a single point is doubled) and its cumulative arc length
    ``s (N,)``; the look-ups the tracking needs."""

    def __init__(self, path: np.ndarray) -> None:
        path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
        if len(path) == 0 or not np.all(np.isfinite(path)):
            raise ValueError("reference path must be a non-empty finite (N, 2) array")
        if len(path) == 1:
            path = np.concatenate([path, path])
        self.points = path
        self.s = arc_lengths(path)

    @property
    def length(self) -> float:
        return float(self.s[-1])

    def project(self, xy: np.ndarray, progress: float, max_deviation: float) -> tuple[float, float]:
        """Progress (arc length, never behind ``progress``) and distance of the projection of ``xy``,
        searched forward from ``progress`` (window −0.5 m … +2·``max_deviation`` + 2 m) so that
        loops are not short-cut."""
        path, s = self.points, self.s
        lo = np.searchsorted(s, progress - 0.5, side="right") - 1
        hi = np.searchsorted(s, progress + 2.0 * max_deviation + 2.0, side="right")
        lo = max(lo, 0)
        hi = min(max(hi, lo + 2), len(path))
        seg, prog, _, _, qx, qy = project_onto_polyline(path, s, xy[0], xy[1], lo, hi - 1)
        if seg < 0:                     # only zero-length segments: the window's first point
            prog, qx, qy = s[lo], path[lo, 0], path[lo, 1]
        return max(float(prog), progress), float(np.hypot(qx - xy[0], qy - xy[1]))

    def point_at(self, s_query: float) -> np.ndarray:
        """The path's point at arc length ``s_query`` (clipped to the path)."""
        return np.array(point_at(self.points, self.s, float(s_query)))

    def points_at(self, s_query: np.ndarray) -> np.ndarray:
        """The path's points ``(len(s_query), 2)`` at the arc lengths ``s_query``."""
        return points_at(self.points, self.s, np.ascontiguousarray(s_query, dtype=np.float64))

    def stretch(self, s_from: float, s_to: float) -> tuple[np.ndarray, float]:
        """The stretch of path covering ``[s_from, s_to]`` (at most 60 points) and the arc length of
        its first point."""
        s = self.s
        lo = max(int(np.searchsorted(s, s_from, side="right")) - 1, 0)
        hi = min(int(np.searchsorted(s, s_to, side="left")) + 1, len(s))
        pts = self.points[lo:max(hi, lo + 2)]
        if len(pts) > 60:
            pts = pts[np.linspace(0, len(pts) - 1, 60).astype(np.int64)]
        return pts, float(s[lo])
