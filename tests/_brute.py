"""Slow, obviously-correct references the fast code is tested against."""

from __future__ import annotations

import heapq
import math

import numpy as np


def square_meets_segment(r: int, c: int, r0: int, c0: int, r1: int, c1: int) -> bool:
    """Does the closed square of cell (r, c) meet the closed segment? Exact (integers, x2)."""
    ax, ay, bx, by = 2 * c0, 2 * r0, 2 * c1, 2 * r1
    xlo, xhi, ylo, yhi = 2 * c - 1, 2 * c + 1, 2 * r - 1, 2 * r + 1
    if max(ax, bx) < xlo or min(ax, bx) > xhi or max(ay, by) < ylo or min(ay, by) > yhi:
        return False
    dx, dy = bx - ax, by - ay
    if dx == 0 and dy == 0:
        return True
    sides = [dx * (py - ay) - dy * (px - ax) for px in (xlo, xhi) for py in (ylo, yhi)]
    return not (all(s > 0 for s in sides) or all(s < 0 for s in sides))


def brute_cells(r0: int, c0: int, r1: int, c1: int) -> set[tuple[int, int]]:
    """Every cell whose closed square meets the segment, by testing the whole bounding box."""
    out = set()
    for r in range(min(r0, r1) - 1, max(r0, r1) + 2):
        for c in range(min(c0, c1) - 1, max(c0, c1) + 2):
            if square_meets_segment(r, c, r0, c0, r1, c1):
                out.add((r, c))
    return out


def brute_segment_free(free: np.ndarray, r0: int, c0: int, r1: int, c1: int) -> bool:
    """Reference collision check built on brute_cells."""
    h, w = free.shape
    return all(0 <= r < h and 0 <= c < w and free[r, c] for r, c in brute_cells(r0, c0, r1, c1))


def dijkstra_length(free: np.ndarray, s: tuple[int, int], t: tuple[int, int]) -> float:
    """Optimal 8-connected no-corner-cutting length by plain Dijkstra (inf if unreachable)."""
    h, w = free.shape
    if not (free[s] and free[t]):
        return math.inf
    dist = {s: 0.0}
    heap = [(0.0, s)]
    while heap:
        d, (r, c) = heapq.heappop(heap)
        if (r, c) == t:
            return d
        if d > dist[(r, c)]:
            continue
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                if dr == dc == 0:
                    continue
                nr, nc = r + dr, c + dc
                if not (0 <= nr < h and 0 <= nc < w and free[nr, nc]):
                    continue
                if dr and dc and not (free[nr, c] and free[r, nc]):
                    continue
                nd = d + (math.sqrt(2) if dr and dc else 1.0)
                if nd < dist.get((nr, nc), math.inf):
                    dist[(nr, nc)] = nd
                    heapq.heappush(heap, (nd, (nr, nc)))
    return math.inf
