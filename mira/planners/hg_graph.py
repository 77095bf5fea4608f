"""HG-PRM's per-query graph: its settings, heuristic, sampling layers and ranked connections.

For one leg (s, t): the Manhattan heuristic excess e(x), the three sampling layers drawn
without replacement (heuristic, boundary, uniform), the dynamic per-node k and the
heuristic-aware candidate ranking, and the leg graph with its counted collision checks and
dynamic-weighted A*. `mira.planners.hg_prm` plans a leg on it (build, search, retry,
shortcut) and holds the planner; LE-HG-PRM reuses both.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numba import njit

from mira.grid.occupancy import OccupancyGrid
from mira.planners.geometry.collision import pairs_free
from mira.planners.graph.roadmap import RoadmapView
from mira.planners.graph.roadmap import graph_astar as weighted_graph_astar

_KEY = np.int64(1) << 32


@dataclass(frozen=True)
class HGPRMParams:
    """HG-PRM settings (spec section 13 defaults; the [DC] values of the 2D adaptation)."""

    RANGES: ClassVar[dict] = {"n_hg": (1, 2**31 - 1), "layers": (0.0, 1.0), "k_b": (1, 4096),
        "k_min": (1, 4096), "k_max": (1, 4096), "r_hg": (0, 1000)}
    """Declared ranges (mira.planners.parameters; unlisted fields: their type's range)."""

    n_hg: int = 300
    """Layered samples per query (besides s and t)."""
    beta: float = 4.0
    """Heuristic-layer sharpness: P(x) ~ exp(-beta e(x)); halved every retry round."""
    layers: tuple[float, float, float] = (0.5, 0.2, 0.3)
    """Fractions of the heuristic, boundary (C <= boundary_clearance) and uniform layers."""
    boundary_clearance: float = 2.0
    """Clearance at or below which a free cell belongs to the boundary layer."""
    k_b: int = 8
    """Base neighbour count of the dynamic k(x)."""
    k_min: int = 3
    """Smallest per-node k."""
    k_max: int = 12
    """Largest per-node k."""
    rank_h: float = 0.5
    """Candidate ranking: dist(a, b) + rank_h |h(a) - h(b)|, h = Manhattan distance to t."""
    eps_w: float = 0.5
    """Dynamic weight: w(x) = 1 + eps_w hE(x) / hE(s)."""
    r_hg: int = 3
    """Retry rounds at most."""
    n_add: int = 100
    """Nodes added per retry round."""


# ------------------------------------------------------------------ heuristic and sampling
def manhattan(cells: np.ndarray, goal: tuple[int, int]) -> np.ndarray:
    """Manhattan distance M(x, goal) of each cell (k, 2)."""
    cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    return np.abs(cells[:, 0] - goal[0]) + np.abs(cells[:, 1] - goal[1])


def heuristic_excess(cells: np.ndarray, s: tuple[int, int], t: tuple[int, int]) -> np.ndarray:
    """e(x) = (M(s,x) + M(x,t) - M(s,t)) / max(M(s,t), 1): 0 on the s-t Manhattan box."""
    m_st = abs(s[0] - t[0]) + abs(s[1] - t[1])
    return (manhattan(cells, s) + manhattan(cells, t) - m_st) / float(max(m_st, 1))


@dataclass
class LegContext:
    """Per-query maps over the free cells: coordinates, e(x), h(x) = M(x, t), taken mask."""

    grid: OccupancyGrid
    s: tuple[int, int]
    t: tuple[int, int]
    flat: np.ndarray
    cells: np.ndarray
    e: np.ndarray
    boundary: np.ndarray
    taken: np.ndarray

    @staticmethod
    def build(grid: OccupancyGrid, s: tuple[int, int], t: tuple[int, int],
              boundary_clearance: float) -> LegContext:
        """Compute e(x) and the boundary layer for one query; s and t start as taken."""
        flat = np.flatnonzero(grid.free.ravel())
        cells = np.column_stack(np.divmod(flat, grid.width)).astype(np.int64)
        e = heuristic_excess(cells, s, t)
        boundary = grid.clearance.ravel()[flat] <= boundary_clearance
        ctx = LegContext(grid, s, t, flat, cells, e, boundary, np.zeros(len(flat), dtype=bool))
        ctx.mark(np.array([s, t], dtype=np.int64))
        return ctx

    def free_index(self, cells: np.ndarray) -> np.ndarray:
        """Index into the free-cell arrays of each (free) cell."""
        cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        return np.searchsorted(self.flat, cells[:, 0] * self.grid.width + cells[:, 1])

    def mark(self, cells: np.ndarray) -> None:
        """Mark cells as nodes already (sampling is without replacement)."""
        self.taken[self.free_index(cells)] = True


def pick(rng: np.random.Generator, available: np.ndarray, count: int,
         log_w: np.ndarray | None = None) -> np.ndarray:
    """`count` free-cell indices among `available`, without replacement, P ~ exp(log_w).

    Efraimidis-Spirakis keys in log space (log Exp(1) - log w, smallest first); uniform when
    `log_w` is None. One rng draw per available cell.
    """
    pool = np.flatnonzero(available)
    count = min(int(count), len(pool))
    if count <= 0:
        return np.empty(0, dtype=np.int64)
    u = rng.random(len(pool))
    if log_w is None:
        key = u
    else:
        with np.errstate(divide="ignore"):
            key = np.log(-np.log1p(-u)) - log_w[pool]
    if count < len(pool):
        part = np.argpartition(key, count - 1)[:count]
        return pool[part[np.argsort(key[part], kind="stable")]]
    return pool[np.argsort(key, kind="stable")]


def layer_counts(count: int, layers: tuple[float, float, float]) -> tuple[int, int, int]:
    """Round the layer fractions of `count` samples (the uniform layer takes the remainder)."""
    n1 = int(math.floor(layers[0] * count + 0.5))
    n2 = int(math.floor(layers[1] * count + 0.5))
    return n1, n2, max(count - n1 - n2, 0)


def layered_sample(ctx: LegContext, count: int, beta: float, layers: tuple[float, float, float],
                   rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """HG-PRM's three sampling layers without replacement: (cells (k, 2), layer ids 1..3).

    Layer 1 ~ exp(-beta e), layer 2 uniform over the boundary cells, layer 3 uniform over F;
    a layer that runs out of cells passes its shortfall on to the uniform layer.
    """
    n1, n2, n3 = layer_counts(count, layers)
    l1 = pick(rng, ~ctx.taken, n1, -beta * ctx.e)
    ctx.taken[l1] = True
    l2 = pick(rng, ~ctx.taken & ctx.boundary, n2)
    ctx.taken[l2] = True
    l3 = pick(rng, ~ctx.taken, n3 + (n1 - len(l1)) + (n2 - len(l2)))
    ctx.taken[l3] = True
    idx = np.concatenate([l1, l2, l3])
    ids = np.repeat(np.array([1, 2, 3], dtype=np.int64), [len(l1), len(l2), len(l3)])
    return ctx.cells[idx], ids


def dynamic_k(e: np.ndarray, p: HGPRMParams) -> np.ndarray:
    """k(x) = clip(round(k_b (1 + 0.5 (1 - min(e, 1)))), k_min, k_max): more along the corridor."""
    k = np.floor(p.k_b * (1.0 + 0.5 * (1.0 - np.minimum(e, 1.0))) + 0.5)
    return np.clip(k, p.k_min, p.k_max).astype(np.int64)


# ------------------------------------------------------------------ the per-query graph
@njit(cache=True, nogil=True)
def ranked_knn_pairs(pts: np.ndarray, h: np.ndarray, sources: np.ndarray, k: np.ndarray,
                     rank_h: float) -> np.ndarray:
    """Pairs (source, node) to each source's k[i] lowest-score nodes, score = d + rank_h |dh|.

    Brute force over all nodes (a per-query graph has a few hundred); ties keep the lower
    node index.
    """
    n = pts.shape[0]
    m = sources.shape[0]
    total = 0
    for i in range(m):
        total += min(k[i], n - 1)
    out = np.empty((total, 2), dtype=np.int64)
    pos = 0
    for i in range(m):
        a = sources[i]
        kk = min(k[i], n - 1)
        if kk <= 0:
            continue
        best_s = np.full(kk, np.inf)
        best_i = np.full(kk, -1, dtype=np.int64)
        for b in range(n):
            if b == a:
                continue
            dr = pts[b, 0] - pts[a, 0]
            dc = pts[b, 1] - pts[a, 1]
            sc = np.sqrt(dr * dr + dc * dc) + rank_h * abs(h[b] - h[a])
            if sc >= best_s[kk - 1]:
                continue
            j = kk - 1
            while j > 0 and best_s[j - 1] > sc:
                best_s[j] = best_s[j - 1]
                best_i[j] = best_i[j - 1]
                j -= 1
            best_s[j] = sc
            best_i[j] = b
        for j in range(kk):
            out[pos, 0] = a
            out[pos, 1] = best_i[j]
            pos += 1
    return out[:pos]


class LegGraph:
    """One query's roadmap: node cells, their h = M(., t), edges and counted collision checks."""

    def __init__(self, grid: OccupancyGrid, t: tuple[int, int]) -> None:
        self.grid = grid
        self.t = t
        self.cells = np.empty((0, 2), dtype=np.int64)
        self.h = np.empty(0, dtype=np.float64)
        self.edges = np.empty((0, 2), dtype=np.int64)
        self.tested = np.empty(0, dtype=np.int64)
        self.collision_checks = 0

    @property
    def n(self) -> int:
        """Number of nodes."""
        return len(self.cells)

    def add(self, cells: np.ndarray) -> np.ndarray:
        """Append distinct new cells as nodes; returns their indices."""
        cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        start = self.n
        self.cells = np.concatenate([self.cells, cells])
        self.h = np.concatenate([self.h, manhattan(cells, self.t).astype(np.float64)])
        return np.arange(start, self.n, dtype=np.int64)

    def ranked_pairs(self, sources: np.ndarray, k: np.ndarray, p: HGPRMParams) -> np.ndarray:
        """Each source's k best other nodes by dist + rank_h |h(a) - h(b)| (exact, ties: index)."""
        sources = np.asarray(sources, dtype=np.int64).reshape(-1)
        if len(sources) == 0 or self.n < 2:
            return np.empty((0, 2), dtype=np.int64)
        return ranked_knn_pairs(self.cells.astype(np.float64), self.h, sources,
                                np.ascontiguousarray(k, dtype=np.int64), p.rank_h)

    def try_pairs(self, pairs: np.ndarray) -> int:
        """Collision-check each untested pair once (counted); free ones become edges."""
        pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
        lo = np.minimum(pairs[:, 0], pairs[:, 1])
        hi = np.maximum(pairs[:, 0], pairs[:, 1])
        keys = np.unique((lo * _KEY + hi)[lo != hi])
        keys = keys[~np.isin(keys, self.tested, assume_unique=True)]
        if len(keys) == 0:
            return 0
        self.tested = np.concatenate([self.tested, keys])
        cand = np.column_stack([keys // _KEY, keys % _KEY])
        ok = pairs_free(self.grid.free, self.cells, cand)
        self.collision_checks += len(cand)
        self.edges = np.concatenate([self.edges, cand[ok]])
        return int(ok.sum())

    def csr(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The undirected graph as CSR arrays (indptr, neighbours, Euclidean weights)."""
        e = self.edges
        a = np.concatenate([e[:, 0], e[:, 1]])
        b = np.concatenate([e[:, 1], e[:, 0]])
        order = np.argsort(a, kind="stable")
        a, b = a[order], b[order]
        d = (self.cells[a] - self.cells[b]).astype(np.float64)
        indptr = np.zeros(self.n + 1, dtype=np.int64)
        np.cumsum(np.bincount(a, minlength=self.n), out=indptr[1:])
        return indptr, b, np.sqrt((d * d).sum(axis=1))

    def search(self, eps_w: float) -> tuple[np.ndarray, float, int]:
        """Dynamic-weighted A* from node 0 (s) to node 1 (t)."""
        indptr, indices, weights = self.csr()
        return weighted_graph_astar(indptr, indices, weights, self.cells.astype(np.float64),
                                    0, 1, eps_w)

    def view(self, refined_from: int) -> RoadmapView:
        """Snapshot for figures; nodes from `refined_from` on were added by retries."""
        return RoadmapView(self.cells.copy(), self.cells[self.edges].copy(),
                           self.cells[refined_from:].copy(), None)
