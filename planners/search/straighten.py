"""Validity-keeping straightening of a grid path: only its key nodes are kept (§2.1.2).

A 24-neighbourhood search follows a straight direction that is not one of its 24 moves by
alternating the two moves around it — (2, −1), (1, −1), (2, −1), … — and every alternation is a
direction change of the polyline. §2.1.2 asks the search to "skip meaningless intermediate nodes
and focus only on the key nodes". :func:`straighten` does that to the path the search returns, in
two passes, each keeping a sub-sequence of the nodes and accepting a chord only if its
centre-to-centre segment touches no blocked cell (``segment_is_free``, the one validity rule):

1. **runs.** From an anchor, the chord is extended along the path by galloping (1, 2, 4, … nodes
   ahead while the chord is free, then a binary search between the last free and the first
   blocked chord), then the anchor moves to its end. This collapses every near-straight run of
   alternating moves in ``O(log run)`` line tests per kept node.
2. **corners.** On the nodes pass 1 kept, each anchor is joined to the farthest of the next
   ``horizon`` nodes it can see (Floyd-style redundant-node removal with a bounded look-ahead).

The result is valid wherever the input is, never longer (triangle inequality), and keeps the
input's route between obstacles (a chord is free, so it passes the obstacles on the same side).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from planners.geometry import segment_is_free
from planners.smoothing import greedy_line_of_sight

#: how many kept nodes ahead pass 2 looks for a visible one
DEFAULT_HORIZON = 12


@njit(cache=True, inline="always")
def _free(blocked: np.ndarray, path: np.ndarray, a: int, b: int) -> bool:
    return segment_is_free(blocked, path[a, 0], path[a, 1], path[b, 0], path[b, 1])


@njit(cache=True)
def _farthest_chord(blocked: np.ndarray, path: np.ndarray, a: int) -> int:
    """The end of the chord pass 1 keeps from anchor ``a``: galloping 1, 2, 4, … nodes ahead while
    the chord is free, then a binary search between the last free and the first blocked chord."""
    n = path.shape[0]
    good = a + 1                            # the path's own step is legal
    bad = n                                 # first index known not visible (n: none yet)
    step = 1
    while good < n - 1:
        c = min(good + step, n - 1)
        if not _free(blocked, path, a, c):
            bad = c
            break
        good = c
        step *= 2
    while bad - good > 1:
        mid = (good + bad) >> 1
        if _free(blocked, path, a, mid):
            good = mid
        else:
            bad = mid
    return good


@njit(cache=True)
def _runs(blocked: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Pass 1: indices kept by galloping chords (first and last always)."""
    kept = [0]
    while kept[-1] < path.shape[0] - 1:
        kept.append(_farthest_chord(blocked, path, kept[-1]))
    return np.array(kept, np.int64)


@njit(cache=True)
def straighten_indices(blocked: np.ndarray, path: np.ndarray, horizon: int) -> np.ndarray:
    """Indices of the nodes of ``path`` that :func:`straighten` keeps (first and last always)."""
    if path.shape[0] < 3:
        return np.arange(path.shape[0])
    first = _runs(blocked, path)
    if horizon < 2 or first.shape[0] < 3:
        return first
    # pass 2: the redundant-node removal of the post-processing, with no clearance
    return first[greedy_line_of_sight(blocked, blocked, path[first], 1.0, 0.0, horizon)]


def straighten(blocked: np.ndarray, path: np.ndarray, horizon: int = DEFAULT_HORIZON) -> np.ndarray:
    """``path`` (``(N, 2)`` cells) reduced to its key nodes (module docstring); ``horizon`` = how
    many nodes ahead pass 2 looks (< 2: pass 1 only)."""
    p = np.ascontiguousarray(path, dtype=np.int64)
    return p[straighten_indices(np.ascontiguousarray(blocked, dtype=np.bool_), p, int(horizon))]
