"""The map's region graph: exact free-space connectivity at block resolution, for guides.

The grid is cut into square blocks; each 4-connected piece of free cells inside a block is a
region. Two regions are adjacent when a free cell of one has a free 4-neighbour in the other,
or a diagonal neighbour across a block corner with both orthogonal cells free. A path of free
cells joins two cells exactly when their regions are joined in this graph, so a search over
its few thousand regions finds a leg's route, including through corridors thinner than a
block that cut the conservative pyramid levels, at a cost that follows the regions, not the
cells. Each region is represented by its cell of largest clearance (lowest row-major index on
ties); edges weigh the distance between the two representatives, which keeps the straight-line
heuristic admissible, and carry the seam cell of largest clearance where the two regions meet
(their portal). A leg's guide runs from its start through the portals of its region chain to
its goal, a blocked segment replaced by a cell path through the regions beside it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from mira.planners.geometry.collision import segment_free
from mira.planners.graph.roadmap import graph_astar

TARGET_BLOCKS_PER_SIDE = 64
"""The region block size is the power of two that gives about this many blocks per side."""


@dataclass(frozen=True, eq=False)
class RegionGraph:
    """Regions of one block size: per-cell region id (-1 blocked), representatives, CSR edges."""

    factor: int
    free: np.ndarray
    region: np.ndarray
    rep: np.ndarray
    coords: np.ndarray
    indptr: np.ndarray
    indices: np.ndarray
    weights: np.ndarray
    portals: np.ndarray
    """Per CSR edge: the cell where its two regions meet (largest clearance on the seam)."""

    @property
    def nbytes(self) -> int:
        """Bytes held (for the cache's budget)."""
        return int(self.region.nbytes + self.rep.nbytes + self.coords.nbytes + self.indptr.nbytes
                   + self.indices.nbytes + self.weights.nbytes + self.portals.nbytes)

    @property
    def size(self) -> int:
        """Number of regions."""
        return int(self.rep.shape[0])


def region_factor(shape: tuple[int, int]) -> int:
    """Block size for a map: the power of two nearest side / 64 (at least 2)."""
    side = max(int(shape[0]), int(shape[1]))
    factor = 2
    while factor * 2 * TARGET_BLOCKS_PER_SIDE <= side * 1.5:
        factor *= 2
    return factor


@njit(cache=True, nogil=True)
def _label_regions(free: np.ndarray, d2: np.ndarray, factor: int, region: np.ndarray
                   ) -> np.ndarray:
    """Flood-fill every block's free pieces into `region` (all -1 on entry); returns reps."""
    h, w = free.shape
    reps = np.empty((64, 2), dtype=np.int64)
    stack = np.empty((factor * factor, 2), dtype=np.int64)
    n = 0
    for br in range(0, h, factor):
        for bc in range(0, w, factor):
            r_hi = min(br + factor, h)
            c_hi = min(bc + factor, w)
            for r0 in range(br, r_hi):
                for c0 in range(bc, c_hi):
                    if not free[r0, c0] or region[r0, c0] >= 0:
                        continue
                    if n == reps.shape[0]:
                        bigger = np.empty((2 * n, 2), dtype=np.int64)
                        bigger[:n] = reps
                        reps = bigger
                    region[r0, c0] = n
                    best_r, best_c, best_d = r0, c0, d2[r0, c0]
                    stack[0, 0], stack[0, 1] = r0, c0
                    top = 1
                    while top > 0:
                        top -= 1
                        r, c = stack[top, 0], stack[top, 1]
                        d = d2[r, c]
                        if d > best_d or (d == best_d and r * w + c < best_r * w + best_c):
                            best_r, best_c, best_d = r, c, d
                        for k in range(4):
                            rr = r + (1 if k == 0 else (-1 if k == 1 else 0))
                            cc = c + (1 if k == 2 else (-1 if k == 3 else 0))
                            if rr < br or rr >= r_hi or cc < bc or cc >= c_hi:
                                continue
                            if free[rr, cc] and region[rr, cc] < 0:
                                region[rr, cc] = n
                                stack[top, 0], stack[top, 1] = rr, cc
                                top += 1
                    reps[n, 0], reps[n, 1] = best_r, best_c
                    n += 1
    return reps[:n]


@njit(cache=True, nogil=True)
def _boundary_pairs(region: np.ndarray, d2: np.ndarray, factor: int) -> np.ndarray:
    """Region pairs (a < b) meeting across a block boundary, with repeats, each with the
    boundary cell of the two of larger clearance (lower row-major index on ties) as
    (a, b, cell): 4-neighbours, and diagonal neighbours across a block corner whose two
    orthogonal cells are free (the grid A*'s diagonal move). Only the cells beside a block
    boundary are visited."""
    h, w = region.shape
    out = np.empty((64, 3), dtype=np.int64)
    n = 0
    for side in range(2):  # 0: across vertical boundaries (c | c + 1), 1: horizontal ones
        lines = (w - 1) // factor if side == 0 else (h - 1) // factor
        length = h if side == 0 else w
        for line in range(lines):
            edge = (line + 1) * factor - 1
            for i in range(length):
                r, c = (i, edge) if side == 0 else (edge, i)
                a = region[r, c]
                if a < 0:
                    continue
                for k in range(3):
                    if side == 0:
                        rr, cc = r + k - 1, c + 1  # right-up, right, right-down
                    else:
                        rr, cc = r + 1, c + k - 1  # down-left, down, down-right
                    if rr < 0 or rr >= h or cc < 0 or cc >= w:
                        continue
                    if k != 1:  # a diagonal step: only across a block corner
                        if side == 1 or (k == 2 and rr % factor != 0) or (k == 0 and
                                                                          r % factor != 0):
                            continue
                        if region[r, cc] < 0 or region[rr, c] < 0:
                            continue
                    b = region[rr, cc]
                    if b < 0 or b == a:
                        continue
                    if n == out.shape[0]:
                        bigger = np.empty((2 * n, 3), dtype=np.int64)
                        bigger[:n] = out
                        out = bigger
                    out[n, 0], out[n, 1] = min(a, b), max(a, b)
                    if k == 0:  # the pair's upper cell first, as for every other step
                        out[n, 2] = r * w + c if d2[r, c] > d2[rr, cc] else rr * w + cc
                    else:
                        out[n, 2] = rr * w + cc if d2[rr, cc] > d2[r, c] else r * w + c
                    n += 1
    return out[:n]


def build_region_graph(free: np.ndarray, d2: np.ndarray, factor: int) -> RegionGraph:
    """The region graph of `free` at block size `factor` (d2: squared clearance, for reps)."""
    free = np.ascontiguousarray(free, dtype=np.bool_)
    region = np.full(free.shape, -1, dtype=np.int32)
    reps = _label_regions(free, d2, int(factor), region)
    pairs = _boundary_pairs(region, d2, int(factor))
    n = len(reps)
    w = free.shape[1]
    if len(pairs):
        key = pairs[:, 0] * n + pairs[:, 1]
        flat = pairs[:, 2]
        order = np.lexsort((flat, -d2.ravel()[flat], key))  # per pair: best portal first
        key, flat = key[order], flat[order]
        first = np.concatenate([[True], key[1:] != key[:-1]])
        key, flat = key[first], flat[first]
        a, b = key // n, key % n
    else:
        a = b = flat = np.zeros(0, dtype=np.int64)
    src = np.concatenate([a, b])
    dst = np.concatenate([b, a])
    gate = np.concatenate([flat, flat])
    order = np.lexsort((dst, src))
    src, dst, gate = src[order], dst[order], gate[order]
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.add.at(indptr, src + 1, 1)
    indptr = np.cumsum(indptr)
    diff = (reps[src] - reps[dst]).astype(np.float64)
    weights = np.sqrt((diff ** 2).sum(axis=1))
    portals = np.column_stack([gate // w, gate % w]).astype(np.int64).reshape(-1, 2)
    return RegionGraph(factor=int(factor), free=free, region=region, rep=reps,
                       coords=reps.astype(np.float64), indptr=indptr,
                       indices=np.ascontiguousarray(dst, dtype=np.int64), weights=weights,
                       portals=portals)


def region_route(rg: RegionGraph, s: tuple[int, int], t: tuple[int, int]) -> np.ndarray:
    """Guide polyline s, the portals of the shortest region chain in order, t; empty when the
    regions of s and t are not joined (or either cell is blocked)."""
    a, b = int(rg.region[s]), int(rg.region[t])
    if a < 0 or b < 0:
        return np.zeros((0, 2), dtype=np.int64)
    if a == b:
        return _free_route(rg.free, rg.region, rg.factor, np.array([a], dtype=np.int64),
                           np.array([s, t], dtype=np.int64))
    nodes, _, _ = graph_astar(rg.indptr, rg.indices, rg.weights, rg.coords, a, b)
    if len(nodes) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    points = np.vstack([np.array([s], dtype=np.int64),
                        _portals(rg.indptr, rg.indices, rg.portals, nodes),
                        np.array([t], dtype=np.int64)])
    return _free_route(rg.free, rg.region, rg.factor, nodes, points)


def pulled_route(rg: RegionGraph, s: tuple[int, int], t: tuple[int, int]) -> np.ndarray:
    """`region_route` with its cell steps pulled taut (`pull_taut`): the same corridor in far
    fewer vertices, so per-vertex work on the guide follows its turns, not its cells."""
    route = region_route(rg, s, t)
    return pull_taut(rg.free, route) if len(route) > 2 else route


@njit(cache=True, nogil=True)
def pull_taut(free: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Forward string pulling: from each kept point, the farthest later point found by
    doubling then bisecting the step whose segment from it is free (the next point when none
    is). Every new segment is checked free; a step of the input is kept as it was."""
    n = points.shape[0]
    keep = np.empty(n, dtype=np.int64)
    keep[0] = 0
    m = 1
    i = 0
    while i < n - 1:
        good = i + 1
        step = 2
        bad = n
        while i + step < n:
            j = i + step
            if segment_free(free, points[i, 0], points[i, 1], points[j, 0], points[j, 1]):
                good = j
                step *= 2
            else:
                bad = j
                break
        if bad == n and good < n - 1:
            j = n - 1
            if segment_free(free, points[i, 0], points[i, 1], points[j, 0], points[j, 1]):
                good = j
            else:
                bad = j
        while bad - good > 1:
            j = (good + bad) // 2
            if segment_free(free, points[i, 0], points[i, 1], points[j, 0], points[j, 1]):
                good = j
            else:
                bad = j
        keep[m] = good
        m += 1
        i = good
    return points[keep[:m]]


@njit(cache=True, nogil=True)
def _free_route(free: np.ndarray, region: np.ndarray, factor: int, nodes: np.ndarray,
                points: np.ndarray) -> np.ndarray:
    """The chain's points with every blocked segment replaced by a shortest 8-connected
    cell path (no corner cutting) through the regions beside it, so the guide stays in free
    space; segment i runs through region nodes[i]."""
    h, w = free.shape
    m = nodes.shape[0]
    side = 3 * factor + 2
    stamp = np.full(side * side, -1, dtype=np.int64)
    parent = np.empty(side * side, dtype=np.int64)
    queue = np.empty(side * side, dtype=np.int64)
    out = np.empty((points.shape[0] + 8, 2), dtype=np.int64)
    out[0] = points[0]
    n = 1
    for i in range(m):
        r0, c0, r1, c1 = points[i, 0], points[i, 1], points[i + 1, 0], points[i + 1, 1]
        if segment_free(free, r0, c0, r1, c1):
            path = points[i + 1:i + 2]
        else:
            lo_r, lo_c = (min(r0, r1) // factor - 1) * factor, (min(c0, c1) // factor - 1) * factor
            path = _window_path(free, region, nodes[max(i - 1, 0)], nodes[i],
                                nodes[min(i + 1, m - 1)], r0, c0, r1, c1, max(lo_r, 0),
                                max(lo_c, 0), side, i, stamp, parent, queue)
        if n + path.shape[0] > out.shape[0]:
            bigger = np.empty((2 * (n + path.shape[0]), 2), dtype=np.int64)
            bigger[:n] = out[:n]
            out = bigger
        out[n:n + path.shape[0]] = path
        n += path.shape[0]
    return out[:n]


@njit(cache=True, nogil=True)
def _window_path(free: np.ndarray, region: np.ndarray, ra: int, rb: int, rc: int, r0: int,
                 c0: int, r1: int, c1: int, lo_r: int, lo_c: int, side: int, mark: int,
                 stamp: np.ndarray, parent: np.ndarray, queue: np.ndarray) -> np.ndarray:
    """Breadth-first cell path (r0, c0) -> (r1, c1), start excluded, over free cells of regions
    ra, rb, rc inside the side x side window at (lo_r, lo_c); the straight step when none."""
    h, w = free.shape
    start = (r0 - lo_r) * side + (c0 - lo_c)
    goal = (r1 - lo_r) * side + (c1 - lo_c)
    if not (0 <= r1 - lo_r < side and 0 <= c1 - lo_c < side):
        fallback = np.empty((1, 2), dtype=np.int64)
        fallback[0, 0], fallback[0, 1] = r1, c1
        return fallback
    stamp[start] = mark
    parent[start] = -1
    queue[0] = start
    head, tail = 0, 1
    found = False
    while head < tail:
        cur = queue[head]
        head += 1
        if cur == goal:
            found = True
            break
        lr, lc = cur // side, cur % side
        for dr in range(-1, 2):
            for dc in range(-1, 2):
                if dr == 0 and dc == 0:
                    continue
                nr, nc = lr + dr, lc + dc
                if nr < 0 or nc < 0 or nr >= side or nc >= side:
                    continue
                gr, gc = nr + lo_r, nc + lo_c
                if gr >= h or gc >= w or not free[gr, gc]:
                    continue
                g = region[gr, gc]
                if g != ra and g != rb and g != rc and not (gr == r1 and gc == c1):
                    continue
                if dr != 0 and dc != 0 and not (free[lr + lo_r, gc] and free[gr, lc + lo_c]):
                    continue
                k = nr * side + nc
                if stamp[k] == mark:
                    continue
                stamp[k] = mark
                parent[k] = cur
                queue[tail] = k
                tail += 1
    if not found:
        fallback = np.empty((1, 2), dtype=np.int64)
        fallback[0, 0], fallback[0, 1] = r1, c1
        return fallback
    length = 0
    k = goal
    while k != start:
        length += 1
        k = parent[k]
    path = np.empty((length, 2), dtype=np.int64)
    k = goal
    for j in range(length - 1, -1, -1):
        path[j, 0], path[j, 1] = k // side + lo_r, k % side + lo_c
        k = parent[k]
    return path


@njit(cache=True, nogil=True)
def _portals(indptr: np.ndarray, indices: np.ndarray, portals: np.ndarray,
             nodes: np.ndarray) -> np.ndarray:
    """The portal cell of each consecutive region pair of a chain."""
    out = np.empty((nodes.shape[0] - 1, 2), dtype=np.int64)
    for i in range(nodes.shape[0] - 1):
        for e in range(indptr[nodes[i]], indptr[nodes[i] + 1]):
            if indices[e] == nodes[i + 1]:
                out[i] = portals[e]
                break
    return out
