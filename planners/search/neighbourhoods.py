"""Move sets: the 8-neighbourhood and the paper's 24-neighbourhood (§2.1.1).

A move ``(dx, dy)`` costs its Euclidean length and is legal only if the segment between the two
cell centres touches no blocked cell (``planners.geometry.segment_is_free``).
"""

from __future__ import annotations

import numpy as np

SQRT2 = float(np.sqrt(2.0))

#: 8-neighbourhood, orthogonal moves first.
MOVES_8 = np.array(
    [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)], dtype=np.int64
)
#: the outer 16 moves of the 24-neighbourhood: max(|dx|, |dy|) == 2.
MOVES_OUTER_16 = np.array(
    [(dx, dy) for dy in range(-2, 3) for dx in range(-2, 3) if max(abs(dx), abs(dy)) == 2],
    dtype=np.int64,
)
#: 24-neighbourhood: all (dx, dy) with max(|dx|, |dy|) <= 2 except (0, 0).
MOVES_24 = np.concatenate([MOVES_8, MOVES_OUTER_16])


def move_costs(moves: np.ndarray) -> np.ndarray:
    return np.hypot(moves[:, 0], moves[:, 1]).astype(np.float64)
