"""An indexed binary heap (decrease-key) in compiled code, shared by the A* searches.

Nodes are integers; the heap orders them by lower f, then higher g, then earlier push
(`order`), which makes every search deterministic. `pos[node]` is the node's heap index,
-1 when never opened and -2 once closed.
"""

from __future__ import annotations

import numpy as np
from numba import njit

OPEN_NEVER = -1
CLOSED = -2


@njit(cache=True, nogil=True)
def _better(f: np.ndarray, g: np.ndarray, order: np.ndarray, a: int, b: int) -> bool:
    """Heap order: lower f, then higher g, then earlier push."""
    if f[a] != f[b]:
        return f[a] < f[b]
    if g[a] != g[b]:
        return g[a] > g[b]
    return order[a] < order[b]


@njit(cache=True, nogil=True)
def sift_up(heap, pos, f, g, order, k):
    """Restore the heap above index k."""
    node = heap[k]
    while k > 0:
        parent = (k - 1) >> 1
        pnode = heap[parent]
        if _better(f, g, order, node, pnode):
            heap[k] = pnode
            pos[pnode] = k
            k = parent
        else:
            break
    heap[k] = node
    pos[node] = k


@njit(cache=True, nogil=True)
def sift_down(heap, pos, f, g, order, k, size):
    """Restore the heap below index k."""
    node = heap[k]
    while True:
        child = 2 * k + 1
        if child >= size:
            break
        if child + 1 < size and _better(f, g, order, heap[child + 1], heap[child]):
            child += 1
        cnode = heap[child]
        if _better(f, g, order, cnode, node):
            heap[k] = cnode
            pos[cnode] = k
            k = child
        else:
            break
    heap[k] = node
    pos[node] = k


@njit(cache=True, nogil=True)
def reconstruct(parent: np.ndarray, goal: int) -> np.ndarray:
    """Node path from the root (parent -1) to `goal`."""
    length = 0
    node = goal
    while node != -1:
        length += 1
        node = parent[node]
    out = np.empty(length, dtype=np.int64)
    node = goal
    k = length - 1
    while node != -1:
        out[k] = node
        node = parent[node]
        k -= 1
    return out
