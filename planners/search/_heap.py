"""4-ary min-heaps on one float key in preallocated arrays, for the compiled searches.

Half the depth of a binary heap and one comparison per level; tie-breaking is folded into the key
(``F - eps·G``, see ``open_list.TIE_EPS``). Both operations sift a "hole" instead of swapping (one
write per level instead of three). One implementation serves two uses:

* **plain** (``heap4_push`` / ``heap4_pop``): the open list of A*, BA* and Theta*, with lazy
  deletion (``open_list.close_best`` skips stale entries, so no decrease-key). A node is pushed at most
  once per closed neighbour, so size the arrays ``moves × cells + 1``.
* **indexed** (``sift_up`` / ``pop`` with a ``pos`` array): BJA*'s open lists with decrease-key,
  ``pos[base + node]`` = the node's slot while it is open (each open node is held once, so
  ``cells + 1`` entries suffice; a decrease-key is ``sift_up`` from the node's slot).

The plain heap passes ``pos=None``: the helpers are inlined into each caller, where numba prunes
the slot writes, so they cost nothing. ``pop`` returns ``(node, size)`` only (read ``keys[0]``
before popping for the top key). numba does not check bounds: the arrays must have room.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def heap4_new(capacity: int) -> tuple[np.ndarray, np.ndarray]:
    """Empty 4-ary heap arrays ``(keys, nodes)`` with room for ``capacity`` entries."""
    capacity = max(capacity, 16)
    return np.empty(capacity, np.float64), np.empty(capacity, np.int32)


@njit(cache=True, inline="always")
def _place(keys: np.ndarray, nodes: np.ndarray, pos, base: int, i: int, key: float, node: int) -> None:
    """Put ``(key, node)`` in slot ``i`` (and record the slot when the heap is indexed)."""
    keys[i] = key
    nodes[i] = node
    if pos is not None:
        pos[base + node] = i


@njit(cache=True, inline="always")
def sift_up(keys: np.ndarray, nodes: np.ndarray, pos, base: int, i: int, key: float, node: int) -> None:
    """Move the hole at slot ``i`` up until ``key`` fits, then put ``(key, node)`` there: a push
    (``i`` = the size) or, on an indexed heap, a decrease-key (``i`` = the node's slot)."""
    while i > 0:
        parent = (i - 1) >> 2
        pk = keys[parent]
        if not key < pk:
            break
        _place(keys, nodes, pos, base, i, pk, nodes[parent])
        i = parent
    _place(keys, nodes, pos, base, i, key, node)


@njit(cache=True, inline="always")
def pop(keys: np.ndarray, nodes: np.ndarray, pos, base: int, size: int) -> tuple:
    """Pop the minimum: ``(node, new size)``. The heap must not be empty."""
    node = nodes[0]
    size -= 1
    lk = keys[size]
    ln = nodes[size]
    i = 0
    while True:
        first = 4 * i + 1
        if first >= size:
            break
        best = first
        bk = keys[first]
        for j in range(first + 1, min(first + 4, size)):
            if keys[j] < bk:
                bk = keys[j]
                best = j
        if not bk < lk:
            break
        _place(keys, nodes, pos, base, i, bk, nodes[best])
        i = best
    if size > 0:
        _place(keys, nodes, pos, base, i, lk, ln)
    return node, size


@njit(cache=True)
def heap4_push(keys: np.ndarray, nodes: np.ndarray, size: int, key: float, node: int) -> int:
    """Push ``(key, node)`` on a plain heap and return the new size."""
    sift_up(keys, nodes, None, 0, size, key, node)
    return size + 1


@njit(cache=True)
def heap4_pop(keys: np.ndarray, nodes: np.ndarray, size: int) -> tuple:
    """Pop the minimum of a plain heap: ``(node, new size)`` (read ``keys[0]`` first for its key)."""
    return pop(keys, nodes, None, 0, size)
