"""Compiled kernels for the single-query tree planners (RRT, RRT*, MMD-RRT).

A tree lives in flat arrays sized for one leg: `nodes` (cap, 2) cells, `parent`, `cost`
(path length from the root), a `slot` grid (the node index at each cell, -1 where none: a
cell holds at most one node), and for RRT* first-child / next-sibling links so a rewire can
propagate its cost change to the descendants. Nearest and near-set queries are exact: a
brute-force scan of a small tree, else a search of the `slot` grid outward from the query
(rings for the nearest node, the radius's box for the near set), with the same results,
ties included, as the scan.

The kernels take pre-drawn samples: the planners draw every random number from the run's
`numpy.random.Generator` in Python, a chunk of iterations at a time, so runs are reproducible
and the deadline can be checked between chunks. Progress lives in a small int64 `stats` array.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from mira.planners.geometry.collision import segment_free

N_NODES = 0
"""stats[N_NODES]: nodes in the tree."""
CHECKS = 1
"""stats[CHECKS]: segment collision checks made."""
REWIRES = 2
"""stats[REWIRES]: RRT* parent changes of existing nodes."""
GOAL = 3
"""stats[GOAL]: RRT / MMD-RRT node index of the goal once connected, else -1."""
ITERATIONS = 4
"""stats[ITERATIONS]: samples consumed."""
N_CAND = 5
"""stats[N_CAND]: RRT* goal candidates recorded."""
FIRST_SOLUTION = 6
"""stats[FIRST_SOLUTION]: iteration at which the first goal connection was found, else -1."""
N_STATS = 7


@dataclass
class Tree:
    """One leg's tree arrays (discarded after the leg)."""

    nodes: np.ndarray
    parent: np.ndarray
    cost: np.ndarray
    child: np.ndarray
    sibling: np.ndarray
    slot: np.ndarray
    cand: np.ndarray
    stats: np.ndarray

    @classmethod
    def rooted(cls, shape: tuple[int, int], capacity: int, root: tuple[int, int]) -> Tree:
        """An empty tree with room for `capacity` nodes, holding only the root."""
        tree = cls(
            nodes=np.zeros((capacity, 2), dtype=np.int64),
            parent=np.full(capacity, -1, dtype=np.int64),
            cost=np.zeros(capacity, dtype=np.float64),
            child=np.full(capacity, -1, dtype=np.int64),
            sibling=np.full(capacity, -1, dtype=np.int64),
            slot=np.full(shape, -1, dtype=np.int64),
            cand=np.zeros(capacity, dtype=np.int64),
            stats=np.zeros(N_STATS, dtype=np.int64),
        )
        tree.nodes[0] = root
        tree.slot[root] = 0
        tree.stats[N_NODES] = 1
        tree.stats[GOAL] = -1
        tree.stats[FIRST_SOLUTION] = -1
        return tree

    @property
    def size(self) -> int:
        """Number of nodes in the tree."""
        return int(self.stats[N_NODES])


SCAN_NODES = 256
"""Trees up to this size are searched by a scan of their nodes, larger ones on the grid."""


@njit(cache=True, nogil=True)
def nearest_scan(nodes: np.ndarray, n: int, r: int, c: int) -> int:
    """Index of the tree node nearest to (r, c) among nodes[:n] (first on ties)."""
    best = -1
    best_d = np.iinfo(np.int64).max
    for i in range(n):
        dr = nodes[i, 0] - r
        dc = nodes[i, 1] - c
        d = dr * dr + dc * dc
        if d < best_d:
            best_d = d
            best = i
    return best


@njit(cache=True, nogil=True)
def _closer(slot: np.ndarray, rr: int, cc: int, r: int, c: int, best: int,
            best_d: int) -> tuple[int, int]:
    """(best, best_d) updated with the node at cell (rr, cc), if any (lower index on ties)."""
    i = slot[rr, cc]
    if i < 0:
        return best, best_d
    d = (rr - r) * (rr - r) + (cc - c) * (cc - c)
    if d < best_d or (d == best_d and i < best):
        return i, d
    return best, best_d


@njit(cache=True, nogil=True)
def nearest_node(nodes: np.ndarray, n: int, slot: np.ndarray, r: int, c: int) -> int:
    """`nearest_scan`'s answer: for a large tree, the cells at Chebyshev distance h = 0, 1, ...
    from (r, c) until no unvisited cell can be as near as the best (every node at squared
    distance below (h+1)^2 has been seen, so ties resolve to the lower index as in the scan)."""
    if n <= SCAN_NODES:
        return nearest_scan(nodes, n, r, c)
    height, width = slot.shape
    best = -1
    best_d = np.iinfo(np.int64).max
    h_max = max(r, height - 1 - r, c, width - 1 - c)
    for h in range(h_max + 1):
        if best >= 0 and best_d < h * h:
            break
        r0, r1 = r - h, r + h
        for cc in range(max(c - h, 0), min(c + h, width - 1) + 1):
            if r0 >= 0:
                best, best_d = _closer(slot, r0, cc, r, c, best, best_d)
            if r1 < height and h > 0:
                best, best_d = _closer(slot, r1, cc, r, c, best, best_d)
        for rr in range(max(r0 + 1, 0), min(r1 - 1, height - 1) + 1):
            if c - h >= 0:
                best, best_d = _closer(slot, rr, c - h, r, c, best, best_d)
            if c + h < width and h > 0:
                best, best_d = _closer(slot, rr, c + h, r, c, best, best_d)
    return best


@njit(cache=True, nogil=True)
def steer(free: np.ndarray, slot: np.ndarray, xr: int, xc: int, sr: int, sc: int,
          eta: float, stats: np.ndarray) -> tuple[int, int, bool]:
    """x_new = round(x_near + min(eta, |d|) d/|d|); False if blocked, x_near, in the tree or
    the segment from x_near is not free (the one segment check is counted in stats)."""
    dr = sr - xr
    dc = sc - xc
    d = np.sqrt(dr * dr + dc * dc)
    if d == 0.0:
        return xr, xc, False
    if d <= eta:
        nr = sr
        nc = sc
    else:
        s = eta / d
        nr = int(np.rint(xr + s * dr))
        nc = int(np.rint(xc + s * dc))
    if not (0 <= nr < free.shape[0] and 0 <= nc < free.shape[1]) or not free[nr, nc]:
        return nr, nc, False
    if (nr == xr and nc == xc) or slot[nr, nc] >= 0:
        return nr, nc, False
    stats[CHECKS] += 1
    if not segment_free(free, xr, xc, nr, nc):
        return nr, nc, False
    return nr, nc, True


@njit(cache=True, nogil=True)
def _add_node(nodes: np.ndarray, parent: np.ndarray, cost: np.ndarray, slot: np.ndarray,
              stats: np.ndarray, r: int, c: int, p: int, cst: float) -> int:
    """Append node (r, c) with parent p and cost cst; returns its index."""
    i = stats[N_NODES]
    nodes[i, 0] = r
    nodes[i, 1] = c
    parent[i] = p
    cost[i] = cst
    slot[r, c] = i
    stats[N_NODES] = i + 1
    return i


@njit(cache=True, nogil=True)
def _dist(r0: int, c0: int, r1: int, c1: int) -> float:
    """Euclidean distance between two cells."""
    dr = r1 - r0
    dc = c1 - c0
    return np.sqrt(dr * dr + dc * dc)


@njit(cache=True, nogil=True)
def rrt_chunk(free: np.ndarray, nodes: np.ndarray, parent: np.ndarray, cost: np.ndarray,
              slot: np.ndarray, eta_map: np.ndarray, samples: np.ndarray, goal_r: int,
              goal_c: int, stats: np.ndarray) -> bool:
    """RRT extension over a chunk of samples, with step and goal radius eta_map[x_near].

    Stops as soon as the goal joins the tree (stats[GOAL] is then its index); returns whether
    it did. One sample is one iteration.
    """
    for k in range(samples.shape[0]):
        stats[ITERATIONS] += 1
        i_near = nearest_node(nodes, stats[N_NODES], slot, samples[k, 0], samples[k, 1])
        xr = nodes[i_near, 0]
        xc = nodes[i_near, 1]
        eta = eta_map[xr, xc]
        nr, nc, ok = steer(free, slot, xr, xc, samples[k, 0], samples[k, 1], eta, stats)
        if not ok:
            continue
        i_new = _add_node(nodes, parent, cost, slot, stats, nr, nc, i_near,
                          cost[i_near] + _dist(xr, xc, nr, nc))
        if nr == goal_r and nc == goal_c:
            stats[GOAL] = i_new
            stats[FIRST_SOLUTION] = stats[ITERATIONS]
            return True
        dg = _dist(nr, nc, goal_r, goal_c)
        if dg <= eta:
            stats[CHECKS] += 1
            if segment_free(free, nr, nc, goal_r, goal_c):
                stats[GOAL] = _add_node(nodes, parent, cost, slot, stats, goal_r, goal_c,
                                        i_new, cost[i_new] + dg)
                stats[FIRST_SOLUTION] = stats[ITERATIONS]
                return True
    return False


@njit(cache=True, nogil=True)
def _unlink_child(child: np.ndarray, sibling: np.ndarray, p: int, v: int) -> None:
    """Remove v from p's child list."""
    if child[p] == v:
        child[p] = sibling[v]
    else:
        u = child[p]
        while sibling[u] != v:
            u = sibling[u]
        sibling[u] = sibling[v]
    sibling[v] = -1


@njit(cache=True, nogil=True)
def _link_child(child: np.ndarray, sibling: np.ndarray, p: int, v: int) -> None:
    """Prepend v to p's child list."""
    sibling[v] = child[p]
    child[p] = v


@njit(cache=True, nogil=True)
def propagate_cost(child: np.ndarray, sibling: np.ndarray, cost: np.ndarray, v: int,
                   delta: float, stack: np.ndarray) -> None:
    """Add `delta` to the cost of every strict descendant of v (after v itself changed)."""
    top = 0
    u = child[v]
    while u >= 0:
        stack[top] = u
        top += 1
        u = sibling[u]
    while top > 0:
        top -= 1
        w = stack[top]
        cost[w] += delta
        u = child[w]
        while u >= 0:
            stack[top] = u
            top += 1
            u = sibling[u]


@njit(cache=True, nogil=True)
def near_set(nodes: np.ndarray, n: int, slot: np.ndarray, r: int, c: int, radius: float,
             cost: np.ndarray, idx: np.ndarray, dist: np.ndarray, key: np.ndarray,
             found: np.ndarray) -> int:
    """Nodes within `radius` of (r, c), sorted by cost(v) + |v - x| (stable in node index);
    returns the count. A large tree is searched in the radius's box of the `slot` grid (the
    nodes found there, gathered in the scratch array `found`, visited in index order, as the
    scan visits them).

    Fills idx / dist / key[:count] with the node, its distance and cost(v) + distance.
    """
    r2 = radius * radius
    if n <= SCAN_NODES:
        order = np.arange(n)
    else:
        h = int(np.floor(radius))
        nf = 0
        for rr in range(max(r - h, 0), min(r + h, slot.shape[0] - 1) + 1):
            for cc in range(max(c - h, 0), min(c + h, slot.shape[1] - 1) + 1):
                i = slot[rr, cc]
                if 0 <= i < n:
                    found[nf] = i
                    nf += 1
        order = np.sort(found[:nf])
    m = 0
    for i in order:
        dr = nodes[i, 0] - r
        dc = nodes[i, 1] - c
        d2 = float(dr * dr + dc * dc)
        if d2 > r2:
            continue
        d = np.sqrt(d2)
        kv = cost[i] + d
        q = m
        while q > 0 and key[q - 1] > kv:
            idx[q] = idx[q - 1]
            dist[q] = dist[q - 1]
            key[q] = key[q - 1]
            q -= 1
        idx[q] = i
        dist[q] = d
        key[q] = kv
        m += 1
    return m


@njit(cache=True, nogil=True)
def rrt_star_chunk(free: np.ndarray, nodes: np.ndarray, parent: np.ndarray, cost: np.ndarray,
                   child: np.ndarray, sibling: np.ndarray, slot: np.ndarray,
                   cand: np.ndarray, samples: np.ndarray, goal_r: int, goal_c: int, eta: float,
                   gamma: float, stats: np.ndarray) -> None:
    """RRT* over a chunk of samples: steer, choose the cheapest free parent in the near set,
    rewire the near set through x_new (costs propagated), and record goal candidates.

    r_n = min(gamma sqrt(ln n / n), eta) with n the tree size including x_new. A node within
    eta of the goal with a free segment to it (or the goal itself) becomes a candidate; the
    caller picks the best candidate by its current cost, which rewiring only ever lowers.
    """
    cap = min(nodes.shape[0], stats[N_NODES] + samples.shape[0])  # nodes by the chunk's end
    idx = np.empty(cap, dtype=np.int64)
    dist = np.empty(cap, dtype=np.float64)
    key = np.empty(cap, dtype=np.float64)
    seg = np.zeros(cap, dtype=np.int8)  # 0 unknown, 1 free, -1 blocked (x_new <-> near node)
    stack = np.empty(cap, dtype=np.int64)
    found = np.empty(cap, dtype=np.int64)  # near_set's scratch
    for k in range(samples.shape[0]):
        stats[ITERATIONS] += 1
        n = stats[N_NODES]
        i_near = nearest_node(nodes, n, slot, samples[k, 0], samples[k, 1])
        xr = nodes[i_near, 0]
        xc = nodes[i_near, 1]
        nr, nc, ok = steer(free, slot, xr, xc, samples[k, 0], samples[k, 1], eta, stats)
        if not ok:
            continue
        n1 = n + 1
        radius = min(gamma * np.sqrt(np.log(n1) / n1), eta)
        m = near_set(nodes, n, slot, nr, nc, radius, cost, idx, dist, key, found)
        best = i_near
        best_c = cost[i_near] + _dist(xr, xc, nr, nc)
        for q in range(m):
            seg[q] = 1 if idx[q] == i_near else 0
        for q in range(m):
            if key[q] >= best_c:
                break
            v = idx[q]
            if v == i_near:
                continue
            stats[CHECKS] += 1
            if segment_free(free, nodes[v, 0], nodes[v, 1], nr, nc):
                seg[q] = 1
                best = v
                best_c = key[q]
                break
            seg[q] = -1
        i_new = _add_node(nodes, parent, cost, slot, stats, nr, nc, best, best_c)
        _link_child(child, sibling, best, i_new)
        for q in range(m):
            v = idx[q]
            if v == best or seg[q] < 0:
                continue
            c_new = best_c + dist[q]
            if c_new >= cost[v] - 1e-9:
                continue
            if seg[q] == 0:
                stats[CHECKS] += 1
                if not segment_free(free, nr, nc, nodes[v, 0], nodes[v, 1]):
                    continue
            _unlink_child(child, sibling, parent[v], v)
            parent[v] = i_new
            _link_child(child, sibling, i_new, v)
            delta = c_new - cost[v]
            cost[v] = c_new
            propagate_cost(child, sibling, cost, v, delta, stack)
            stats[REWIRES] += 1
        hit = nr == goal_r and nc == goal_c
        if not hit and _dist(nr, nc, goal_r, goal_c) <= eta:
            stats[CHECKS] += 1
            hit = segment_free(free, nr, nc, goal_r, goal_c)
        if hit:
            cand[stats[N_CAND]] = i_new
            stats[N_CAND] += 1
            if stats[FIRST_SOLUTION] < 0:
                stats[FIRST_SOLUTION] = stats[ITERATIONS]


@njit(cache=True, nogil=True)
def best_candidate(nodes: np.ndarray, cost: np.ndarray, cand: np.ndarray, n_cand: int,
                   goal_r: int, goal_c: int) -> tuple[int, float]:
    """The candidate with the least cost(v) + |v - goal| (first on ties), and that cost."""
    best = -1
    best_c = np.inf
    for q in range(n_cand):
        v = cand[q]
        cv = cost[v] + _dist(nodes[v, 0], nodes[v, 1], goal_r, goal_c)
        if cv < best_c:
            best_c = cv
            best = v
    return best, best_c


@njit(cache=True, nogil=True)
def tree_path(nodes: np.ndarray, parent: np.ndarray, leaf: int) -> np.ndarray:
    """Cells from the root to `leaf` along the parent links, (k, 2)."""
    depth = 0
    v = leaf
    while v >= 0:
        depth += 1
        v = parent[v]
    out = np.empty((depth, 2), dtype=np.int64)
    v = leaf
    for i in range(depth - 1, -1, -1):
        out[i, 0] = nodes[v, 0]
        out[i, 1] = nodes[v, 1]
        v = parent[v]
    return out
