"""A binary min-heap on preallocated arrays, for the compiled searches.

Entries are ``(key, tie, node)``: ordered by ``key`` then by ``tie`` (smaller first). Stale entries
are skipped by the caller (lazy deletion), so the heap never needs decrease-key.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def heap_new(capacity: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return (np.empty(capacity, np.float64), np.empty(capacity, np.float64),
            np.empty(capacity, np.int64))


@njit(cache=True)
def _less(keys: np.ndarray, ties: np.ndarray, i: int, j: int) -> bool:
    return keys[i] < keys[j] or (keys[i] == keys[j] and ties[i] < ties[j])


@njit(cache=True)
def heap_push(keys: np.ndarray, ties: np.ndarray, nodes: np.ndarray, size: int,
              key: float, tie: float, node: int) -> int:
    """Push and return the new size (the arrays must have room)."""
    i = size
    keys[i] = key
    ties[i] = tie
    nodes[i] = node
    while i > 0:
        parent = (i - 1) >> 1
        if _less(keys, ties, i, parent):
            keys[i], keys[parent] = keys[parent], keys[i]
            ties[i], ties[parent] = ties[parent], ties[i]
            nodes[i], nodes[parent] = nodes[parent], nodes[i]
            i = parent
        else:
            break
    return size + 1


@njit(cache=True)
def heap_pop(keys: np.ndarray, ties: np.ndarray, nodes: np.ndarray, size: int) -> tuple:
    """Pop the minimum: returns ``(key, node, new_size)``."""
    key = keys[0]
    node = nodes[0]
    size -= 1
    keys[0] = keys[size]
    ties[0] = ties[size]
    nodes[0] = nodes[size]
    i = 0
    while True:
        left = 2 * i + 1
        if left >= size:
            break
        best = left
        right = left + 1
        if right < size and _less(keys, ties, right, left):
            best = right
        if _less(keys, ties, best, i):
            keys[i], keys[best] = keys[best], keys[i]
            ties[i], ties[best] = ties[best], ties[i]
            nodes[i], nodes[best] = nodes[best], nodes[i]
            i = best
        else:
            break
    return key, node, size
