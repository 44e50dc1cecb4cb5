"""Exact collision tests of the car's rectangle against grid cells and discs (numba).

Used by the standalone simulation (:mod:`planners.simulation`) to detect collisions and by the
fusion's path-feasibility check; the DWA itself uses a conservative disc cover of the car.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def _rect_corners(x, y, phi, hl, hw):
    c = np.cos(phi)
    s = np.sin(phi)
    out = np.empty((4, 2))
    k = 0
    for a, b in ((hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw)):
        out[k, 0] = x + a * c - b * s
        out[k, 1] = y + a * s + b * c
        k += 1
    return out


@njit(cache=True)
def rect_hits_static(x: float, y: float, phi: float, hl: float, hw: float, blocked: np.ndarray,
                     res: float) -> bool:
    """True if the rectangle (centre, heading, half length/width) overlaps a blocked cell or leaves
    the map (separating-axis test against each nearby cell square)."""
    h, w = blocked.shape
    cs = _rect_corners(x, y, phi, hl, hw)
    xmin, xmax = cs[:, 0].min(), cs[:, 0].max()
    ymin, ymax = cs[:, 1].min(), cs[:, 1].max()
    if xmin < 0.0 or ymin < 0.0 or xmax > w * res or ymax > h * res:
        return True
    c = np.cos(phi)
    s = np.sin(phi)
    for cy in range(int(np.floor(ymin / res)), int(np.floor(ymax / res)) + 1):
        for cx in range(int(np.floor(xmin / res)), int(np.floor(xmax / res)) + 1):
            if cy < 0 or cx < 0 or cy >= h or cx >= w or not blocked[cy, cx]:
                continue
            # square's axes are already separated by the bounding box test above; the rectangle's:
            sep = False
            for ax, ay, half in ((c, s, hl), (-s, c, hw)):
                px = ((cx + 0.5) * res - x) * ax + ((cy + 0.5) * res - y) * ay
                r_sq = 0.5 * res * (abs(ax) + abs(ay))
                if abs(px) > half + r_sq:
                    sep = True
                    break
            if not sep:
                return True
    return False


@njit(cache=True)
def rect_disc_gap(x: float, y: float, phi: float, hl: float, hw: float, qx: float, qy: float,
                  r: float) -> float:
    """Distance between the rectangle and a disc (negative when they overlap)."""
    c = np.cos(phi)
    s = np.sin(phi)
    lx = (qx - x) * c + (qy - y) * s
    ly = -(qx - x) * s + (qy - y) * c
    dx = max(abs(lx) - hl, 0.0)
    dy = max(abs(ly) - hw, 0.0)
    return np.hypot(dx, dy) - r
