"""A binary min-heap on preallocated arrays, for the compiled searches.

Entries are ``(key, tie, node)``: ordered by ``key`` then by ``tie`` (smaller first). A* passes
``key = f = g + h`` and ``tie = h``, so among equal ``f`` the entry with the larger ``g`` (the one
nearer the goal) comes first — the tie-breaking that keeps A* from expanding whole plateaus of
equal ``f``. Stale entries are skipped by the caller (lazy deletion), so the heap never needs
decrease-key.

Sifting moves a "hole" instead of swapping (one write per level instead of three), which is
what makes the heap tight. The arrays have a fixed capacity; callers that may exceed it call
:func:`heap_reserve` before pushing.

Signatures (``heap_new``, ``heap_push``, ``heap_pop``) are shared with the BJA* kernel.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def heap_new(capacity: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Empty heap arrays ``(keys, ties, nodes)`` with room for ``capacity`` entries."""
    capacity = max(capacity, 16)
    return (np.empty(capacity, np.float64), np.empty(capacity, np.float64),
            np.empty(capacity, np.int64))


@njit(cache=True)
def heap_reserve(keys: np.ndarray, ties: np.ndarray, nodes: np.ndarray, size: int,
                 extra: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return heap arrays with room for ``size + extra`` entries (the same arrays if they fit,
    else copies of twice the needed size holding the first ``size`` entries)."""
    if size + extra <= keys.shape[0]:
        return keys, ties, nodes
    cap = 2 * (size + extra)
    k2 = np.empty(cap, np.float64)
    t2 = np.empty(cap, np.float64)
    n2 = np.empty(cap, np.int64)
    k2[:size] = keys[:size]
    t2[:size] = ties[:size]
    n2[:size] = nodes[:size]
    return k2, t2, n2


@njit(cache=True)
def heap_push(keys: np.ndarray, ties: np.ndarray, nodes: np.ndarray, size: int,
              key: float, tie: float, node: int) -> int:
    """Push and return the new size (the arrays must have room)."""
    i = size
    while i > 0:
        parent = (i - 1) >> 1
        pk = keys[parent]
        if key < pk or (key == pk and tie < ties[parent]):
            keys[i] = pk
            ties[i] = ties[parent]
            nodes[i] = nodes[parent]
            i = parent
        else:
            break
    keys[i] = key
    ties[i] = tie
    nodes[i] = node
    return size + 1


@njit(cache=True)
def heap_pop(keys: np.ndarray, ties: np.ndarray, nodes: np.ndarray, size: int) -> tuple:
    """Pop the minimum: returns ``(key, node, new_size)``. The heap must not be empty."""
    key = keys[0]
    node = nodes[0]
    size -= 1
    if size == 0:
        return key, node, 0
    # sift the last entry down from the root
    lk = keys[size]
    lt = ties[size]
    ln = nodes[size]
    i = 0
    while True:
        child = 2 * i + 1
        if child >= size:
            break
        right = child + 1
        if right < size:
            rk = keys[right]
            ck = keys[child]
            if rk < ck or (rk == ck and ties[right] < ties[child]):
                child = right
        ck = keys[child]
        if ck < lk or (ck == lk and ties[child] < lt):
            keys[i] = ck
            ties[i] = ties[child]
            nodes[i] = nodes[child]
            i = child
        else:
            break
    keys[i] = lk
    ties[i] = lt
    nodes[i] = ln
    return key, node, size
