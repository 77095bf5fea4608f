"""The planners' collision model: exact supercover traversal and batched segment checks.

A segment between two cell centres is free when every cell whose *closed* square
``[r-.5, r+.5] x [c-.5, c+.5]`` meets it is in bounds and free. Passing exactly through a
cell corner therefore touches both side cells, so a diagonal step past an obstacle corner is
blocked. The walk below is an integer DDA: the k-th crossing of a column boundary happens at
``t = (2k+1) / (2|dc|)`` and of a row boundary at ``t = (2k+1) / (2|dr|)``; comparing the
cross-multiplied numerators orders the crossings exactly, and an equality is a corner.

The independent validator (`mira.validate.validator`) deliberately uses different code.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def _cell_ok(free: np.ndarray, r: int, c: int) -> bool:
    """True when (r, c) is inside the grid and free."""
    return 0 <= r < free.shape[0] and 0 <= c < free.shape[1] and free[r, c]


@njit(cache=True, nogil=True)
def segment_free(free: np.ndarray, r0: int, c0: int, r1: int, c1: int) -> bool:
    """True when the segment between cell centres (r0, c0) and (r1, c1) touches only free cells."""
    if not _cell_ok(free, r0, c0):
        return False
    dr = r1 - r0
    dc = c1 - c0
    sy = 1 if dr > 0 else (-1 if dr < 0 else 0)
    sx = 1 if dc > 0 else (-1 if dc < 0 else 0)
    ay = abs(dr)
    ax = abs(dc)
    r = r0
    c = c0
    i = 0
    j = 0
    while i < ax or j < ay:
        if i < ax and j < ay:
            cmp = (2 * i + 1) * ay - (2 * j + 1) * ax
        elif i < ax:
            cmp = -1
        else:
            cmp = 1
        if cmp < 0:
            c += sx
            i += 1
        elif cmp > 0:
            r += sy
            j += 1
        else:
            if not _cell_ok(free, r, c + sx) or not _cell_ok(free, r + sy, c):
                return False
            r += sy
            c += sx
            i += 1
            j += 1
        if not _cell_ok(free, r, c):
            return False
    return True


@njit(cache=True, nogil=True)
def supercover_cells(r0: int, c0: int, r1: int, c1: int) -> np.ndarray:
    """Every cell (k, 2) whose closed square meets the segment, in walk order (may be off-grid)."""
    dr = r1 - r0
    dc = c1 - c0
    sy = 1 if dr > 0 else (-1 if dr < 0 else 0)
    sx = 1 if dc > 0 else (-1 if dc < 0 else 0)
    ay = abs(dr)
    ax = abs(dc)
    n_corner_max = min(ax, ay)
    out = np.empty((ax + ay + 1 + 2 * n_corner_max, 2), dtype=np.int64)
    n = 0
    r = r0
    c = c0
    out[n, 0] = r
    out[n, 1] = c
    n += 1
    i = 0
    j = 0
    while i < ax or j < ay:
        if i < ax and j < ay:
            cmp = (2 * i + 1) * ay - (2 * j + 1) * ax
        elif i < ax:
            cmp = -1
        else:
            cmp = 1
        if cmp < 0:
            c += sx
            i += 1
        elif cmp > 0:
            r += sy
            j += 1
        else:
            out[n, 0] = r
            out[n, 1] = c + sx
            out[n + 1, 0] = r + sy
            out[n + 1, 1] = c
            n += 2
            r += sy
            c += sx
            i += 1
            j += 1
        out[n, 0] = r
        out[n, 1] = c
        n += 1
    return out[:n]


@njit(cache=True, nogil=True)
def segments_free(free: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """Batched check: `segments` is (n, 4) int64 rows (r0, c0, r1, c1); returns (n,) bool."""
    n = segments.shape[0]
    out = np.empty(n, dtype=np.bool_)
    for k in range(n):
        out[k] = segment_free(free, segments[k, 0], segments[k, 1], segments[k, 2],
                              segments[k, 3])
    return out


@njit(cache=True, nogil=True)
def pairs_free(free: np.ndarray, points: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """Batched check of segments between `points[pairs[:, 0]]` and `points[pairs[:, 1]]`."""
    n = pairs.shape[0]
    out = np.empty(n, dtype=np.bool_)
    for k in range(n):
        a = pairs[k, 0]
        b = pairs[k, 1]
        out[k] = segment_free(free, points[a, 0], points[a, 1], points[b, 0], points[b, 1])
    return out


@njit(cache=True, nogil=True)
def greedy_shortcut(free: np.ndarray, path: np.ndarray) -> tuple[np.ndarray, int]:
    """The common post-processor: from each waypoint jump to the farthest later free waypoint.

    Scans j from the last waypoint down to i+2 (j = i+1 is the path's own edge and is kept
    unchecked). Returns the shortened path and the number of segment checks it made.
    """
    n = path.shape[0]
    if n <= 2:
        return path.copy(), 0
    keep = np.empty(n, dtype=np.int64)
    m = 0
    keep[m] = 0
    m += 1
    checks = 0
    i = 0
    while i < n - 1:
        j = n - 1
        while j > i + 1:
            checks += 1
            if segment_free(free, path[i, 0], path[i, 1], path[j, 0], path[j, 1]):
                break
            j -= 1
        keep[m] = j
        m += 1
        i = j
    out = np.empty((m, 2), dtype=np.int64)
    for k in range(m):
        out[k, 0] = path[keep[k], 0]
        out[k, 1] = path[keep[k], 1]
    return out, checks


def dedupe_consecutive(path: np.ndarray) -> np.ndarray:
    """Drop consecutive duplicate waypoints (a planner may emit them; the shortcut expects none)."""
    path = np.ascontiguousarray(np.asarray(path, dtype=np.int64).reshape(-1, 2))
    return _dedupe(path) if len(path) > 1 else path


@njit(cache=True, nogil=True)
def _dedupe(path: np.ndarray) -> np.ndarray:
    keep = np.ones(path.shape[0], dtype=np.bool_)
    for i in range(1, path.shape[0]):
        keep[i] = path[i, 0] != path[i - 1, 0] or path[i, 1] != path[i - 1, 1]
    return path[keep]


def polyline_length(path: np.ndarray) -> float:
    """Euclidean length of a waypoint polyline, in cells."""
    path = np.ascontiguousarray(np.asarray(path, dtype=np.float64).reshape(-1, 2))
    return float(_segments(path).sum()) if len(path) >= 2 else 0.0  # numpy's pairwise sum


@njit(cache=True, nogil=True)
def _segments(path: np.ndarray) -> np.ndarray:
    """Each segment's length sqrt(dr^2 + dc^2)."""
    n = path.shape[0] - 1
    seg = np.empty(n)
    for i in range(n):
        dr = path[i + 1, 0] - path[i, 0]
        dc = path[i + 1, 1] - path[i, 1]
        seg[i] = np.sqrt(dr * dr + dc * dc)
    return seg
