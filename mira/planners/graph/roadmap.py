"""A persistent, growable roadmap on grid cells: kNN connection, tested-pair memory, graph A*.

Shared by PRM, PRM*, PRM-Rebuild and the MIRA-PRM family. Nodes are cells (cell centres);
an edge joins two nodes whose segment is free under the common collision model, weighted by
its Euclidean length. Every pair is collision-checked at most once per map version (the
tested-pair set), and every check is counted. Nodes can be retired (map repair): they stop
being resident and their edges go, but indices stay stable.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.spatial import cKDTree

from mira.grid.occupancy import OccupancyGrid
from mira.planners.geometry.heap import CLOSED, reconstruct, sift_down, sift_up
from mira.planners.graph.kernels import (
    accepted_knn_connect,
    add_cells,
    build_csr,
    check_new_pairs,
    component_labels,
    incremental_knn_pairs,
)
from mira.planners.prepared import grid_pool


@njit(cache=True, nogil=True)
def graph_astar(indptr: np.ndarray, indices: np.ndarray, weights: np.ndarray,
                coords: np.ndarray, s: int, t: int,
                eps_w: float = 0.0) -> tuple[np.ndarray, float, int]:
    """A* on a CSR graph with the Euclidean heuristic hE: (node path, length, expansions).

    With eps_w > 0 it is HG-PRM's dynamic-weighted A*: f = g + w hE, w = 1 + eps_w hE / hE(s)
    (no reopening: that heuristic is inconsistent, as in plain weighted A*). eps_w = 0 is plain,
    optimal A*. Ties: lower f, then higher g, then first pushed. Empty path when unreachable.
    """
    n = indptr.shape[0] - 1
    g = np.full(n, np.inf)
    f = np.empty(n)
    order = np.empty(n, dtype=np.int64)
    parent = np.empty(n, dtype=np.int64)
    pos = np.full(n, -1, dtype=np.int64)
    heap = np.empty(n, dtype=np.int64)
    tr = coords[t, 0]
    tc = coords[t, 1]
    h_s = np.sqrt((coords[s, 0] - tr) ** 2 + (coords[s, 1] - tc) ** 2)
    scale = eps_w / h_s if h_s > 0.0 else 0.0
    g[s] = 0.0
    parent[s] = -1
    f[s] = h_s * (1.0 + scale * h_s)
    order[s] = 0
    counter = 1
    heap[0] = s
    pos[s] = 0
    size = 1
    expansions = 0
    found = False
    while size > 0:
        cur = heap[0]
        size -= 1
        if size > 0:
            heap[0] = heap[size]
            pos[heap[0]] = 0
            sift_down(heap, pos, f, g, order, 0, size)
        pos[cur] = CLOSED
        expansions += 1
        if cur == t:
            found = True
            break
        for e in range(indptr[cur], indptr[cur + 1]):
            nb = indices[e]
            if pos[nb] == CLOSED:
                continue
            cand = g[cur] + weights[e]
            if cand < g[nb]:
                g[nb] = cand
                h = np.sqrt((coords[nb, 0] - tr) ** 2 + (coords[nb, 1] - tc) ** 2)
                f[nb] = cand + h * (1.0 + scale * h)
                parent[nb] = cur
                order[nb] = counter
                counter += 1
                if pos[nb] < 0:
                    heap[size] = nb
                    pos[nb] = size
                    size += 1
                sift_up(heap, pos, f, g, order, pos[nb])
    if not found:
        return np.empty(0, dtype=np.int64), np.inf, expansions
    return reconstruct(parent, t), g[t], expansions


@dataclass(frozen=True)
class Query:
    """A roadmap query result: node indices of the path, its cells, length and expansions."""

    nodes: np.ndarray
    cells: np.ndarray
    length: float
    expansions: int

    @property
    def success(self) -> bool:
        """True when a path was found."""
        return len(self.nodes) > 0


@dataclass(frozen=True)
class RoadmapView:
    """A snapshot of a roadmap for figures: resident cells, edges, refinement nodes, density."""

    cells: np.ndarray
    edges: np.ndarray
    refined: np.ndarray
    density_source: np.ndarray | Callable[[], np.ndarray] | None

    @property
    def density(self) -> np.ndarray | None:
        """The sampling density, evaluated on first use (after the timed run, for figures)."""
        src = self.density_source
        return src() if callable(src) else src

    @staticmethod
    def of(rm: Roadmap, refined: list[int],
           density: np.ndarray | Callable[[], np.ndarray] | None) -> RoadmapView:
        """Snapshot `rm`; `refined` are node indices added by feedback or repair; `density` may
        be a function, so a planner never pays for a dense map that only a figure needs."""
        alive = rm.alive
        is_refined = np.zeros(rm.n, dtype=bool)
        is_refined[np.asarray(refined, dtype=np.int64)] = True
        return RoadmapView(rm.cells[alive].copy(), rm.cells[rm.edge_array()].copy(),
                           rm.cells[alive & is_refined].copy(), density)


NEIGHBOURS_CANDIDATES = "candidates"
"""k nearest = the k nearest other nodes are the candidate pairs; each is checked once and
kept only when free (a rejected candidate is not replaced)."""
NEIGHBOURS_ACCEPTED = "accepted"
"""k nearest = walk the nearest nodes in order until k of them are joined by free segments."""
NEIGHBOUR_RULES = (NEIGHBOURS_CANDIDATES, NEIGHBOURS_ACCEPTED)


class Roadmap:
    """An undirected roadmap over grid cells with counted, memoised collision checks.

    `neighbours` is how every k-nearest connection of this roadmap reads "k nearest"
    (`NEIGHBOURS_CANDIDATES` or `NEIGHBOURS_ACCEPTED`); `max_scan` bounds the candidates an
    accepted-rule node examines (0: no bound).
    """

    def __init__(self, grid: OccupancyGrid, capacity: int = 512,
                 neighbours: str = NEIGHBOURS_CANDIDATES, max_scan: int = 0) -> None:
        if neighbours not in NEIGHBOUR_RULES:
            raise ValueError(f"neighbours must be one of {NEIGHBOUR_RULES}, not {neighbours!r}")
        self.grid = grid
        self.neighbours = neighbours
        self.max_scan = int(max_scan)
        self._cells = np.empty((max(capacity, 16), 2), dtype=np.int64)
        self._alive = np.zeros(max(capacity, 16), dtype=bool)
        self.n = 0
        # Node index of the resident node at each cell (-1: none): vectorised lookups. Borrowed
        # from the shape's pool (all -1) and given back by `release`, so a roadmap costs what
        # its nodes touch, not the map's area.
        self._pool = grid_pool(grid.shape, "node_at", np.int32, -1)
        self._at = self._pool.borrow()
        self._edges = np.empty((0, 2), dtype=np.int64)
        self._edge_alive = np.empty(0, dtype=bool)
        self._tested = np.empty(0, dtype=np.int64)
        self.collision_checks = 0
        self.resident_max = 0
        self._csr: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._tree: cKDTree | None = None

    # ------------------------------------------------------------------ nodes
    @property
    def cells(self) -> np.ndarray:
        """(n, 2) cells of every node ever added (retired ones included; see `alive`)."""
        return self._cells[: self.n]

    @property
    def alive(self) -> np.ndarray:
        """(n,) mask of resident nodes."""
        return self._alive[: self.n]

    @property
    def resident(self) -> int:
        """Number of resident nodes now."""
        return int(self.alive.sum())

    @property
    def node_at(self) -> np.ndarray:
        """(H, W) index of the resident node at each cell, -1 where there is none (read-only)."""
        view = self._at.view()
        view.setflags(write=False)
        return view

    def release(self) -> None:
        """Give the node index back to its pool (the roadmap cannot take nodes afterwards)."""
        if self._at is None:
            return
        cells = self._cells[: self.n]
        self._at[cells[:, 0], cells[:, 1]] = -1
        self._pool.give_back(self._at)
        self._at = None

    def index_of(self, cell: tuple[int, int]) -> int | None:
        """Node index of a resident node at `cell`, else None."""
        r, c = int(cell[0]), int(cell[1])
        if not (0 <= r < self._at.shape[0] and 0 <= c < self._at.shape[1]):
            return None
        i = int(self._at[r, c])
        return i if i >= 0 else None

    def add_nodes(self, cells: np.ndarray) -> np.ndarray:
        """Add cells as nodes (a cell already resident returns its existing index)."""
        cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        if len(cells) == 0:
            return np.empty(0, dtype=np.int64)
        while self.n + len(cells) > len(self._cells):
            self._grow()
        out, self.n = add_cells(self._at, self._cells, self._alive, self.n,
                                np.ascontiguousarray(cells))
        self.resident_max = max(self.resident_max, self.resident)
        self._tree = None
        self._csr = None
        return out

    def _grow(self) -> None:
        cap = 2 * len(self._cells)
        cells = np.empty((cap, 2), dtype=np.int64)
        cells[: self.n] = self._cells[: self.n]
        alive = np.zeros(cap, dtype=bool)
        alive[: self.n] = self._alive[: self.n]
        self._cells, self._alive = cells, alive

    def retire_nodes(self, idx: np.ndarray) -> int:
        """Remove nodes from residency (and their edges); returns how many were resident."""
        idx = np.asarray(idx, dtype=np.int64).reshape(-1)
        idx = idx[self._alive[idx]]
        if len(idx) == 0:
            return 0
        self._alive[idx] = False
        self._at[self._cells[idx, 0], self._cells[idx, 1]] = -1
        dead = ~self._alive[: self.n]
        self._edge_alive &= ~(dead[self._edges[:, 0]] | dead[self._edges[:, 1]])
        self._tree = None
        self._csr = None
        return len(idx)

    # ------------------------------------------------------------------ edges
    @property
    def n_edges(self) -> int:
        """Number of live edges."""
        return int(self._edge_alive.sum())

    def edge_array(self) -> np.ndarray:
        """(E, 2) node pairs of the live edges."""
        return self._edges[self._edge_alive]

    def try_pairs(self, pairs: np.ndarray) -> int:
        """Collision-check the untested pairs among `pairs` once each; free ones become edges.

        Returns the number of new edges.
        """
        pairs = np.ascontiguousarray(np.asarray(pairs, dtype=np.int64).reshape(-1, 2))
        if len(pairs) == 0:
            return 0
        self._tested, new, checks = check_new_pairs(self.grid.free, self._cells, pairs,
                                                    self._tested)
        self.collision_checks += int(checks)
        if len(new):
            self._edges = np.concatenate([self._edges, new])
            self._edge_alive = np.concatenate([self._edge_alive, np.ones(len(new), dtype=bool)])
            self._csr = None
        return int(len(new))

    def retire_edges_where(self, bad: np.ndarray) -> int:
        """Retire the live edges flagged in `bad` (aligned with `edge_array()`); returns count."""
        live = np.flatnonzero(self._edge_alive)
        hit = live[np.asarray(bad, dtype=bool)]
        self._edge_alive[hit] = False
        if len(hit):
            self._csr = None
        return int(len(hit))

    # -------------------------------------------------------------- neighbours
    def alive_tree(self) -> tuple[cKDTree, np.ndarray]:
        """KD-tree over the resident nodes (cached until nodes change) and their indices."""
        if self._tree is None:
            idx = np.flatnonzero(self.alive)
            self._tree = cKDTree(self._cells[idx].astype(np.float64))
            self._tree_idx = idx
        return self._tree, self._tree_idx

    def knn_pairs(self, sources: np.ndarray, k: np.ndarray | int) -> np.ndarray:
        """Pairs (source, neighbour) to each source's k nearest other resident nodes."""
        sources = np.asarray(sources, dtype=np.int64).reshape(-1)
        if len(sources) == 0:
            return np.empty((0, 2), dtype=np.int64)
        k_arr = np.broadcast_to(np.asarray(k, dtype=np.int64), sources.shape)
        tree, idx = self.alive_tree()
        kmax = int(min(k_arr.max() + 1, len(idx)))
        if kmax <= 1:
            return np.empty((0, 2), dtype=np.int64)
        _, nb = tree.query(self._cells[sources].astype(np.float64), k=kmax)
        nb = idx[np.asarray(nb).reshape(len(sources), kmax)]
        # Cells are distinct, so each source is its own nearest neighbour (column 0).
        nb = nb[:, 1:]
        take = np.arange(kmax - 1)[None, :] < k_arr[:, None]
        src = np.broadcast_to(sources[:, None], nb.shape)
        return np.column_stack([src[take], nb[take]])

    def _accepted(self, sources: np.ndarray, k: np.ndarray, cand: np.ndarray,
                  cand_count: np.ndarray) -> int:
        """Run the accepted-neighbour kernel and merge its tested pairs and edges."""
        live = self.edge_array()
        live_keys = np.sort((live[:, 0] << 32) | live[:, 1]) if len(live) else \
            np.empty(0, dtype=np.int64)
        keys, new, checks = accepted_knn_connect(
            self.grid.free, self._cells, np.ascontiguousarray(sources, dtype=np.int64),
            np.ascontiguousarray(k, dtype=np.int64), np.ascontiguousarray(cand, dtype=np.int64),
            np.ascontiguousarray(cand_count, dtype=np.int64), self._tested, live_keys,
            self.max_scan)
        self.collision_checks += int(checks)
        if len(keys):
            self._tested = np.union1d(self._tested, keys)
        if len(new):
            self._edges = np.concatenate([self._edges, new])
            self._edge_alive = np.concatenate([self._edge_alive, np.ones(len(new), dtype=bool)])
            self._csr = None
        return int(len(new))

    def connect_nodes(self, sources: np.ndarray, k: np.ndarray | int) -> int:
        """Connect resident `sources` to their k nearest other resident nodes (this roadmap's
        neighbour rule); returns the number of new edges."""
        sources = np.asarray(sources, dtype=np.int64).reshape(-1)
        if len(sources) == 0:
            return 0
        k_arr = np.broadcast_to(np.asarray(k, dtype=np.int64), sources.shape)
        if self.neighbours == NEIGHBOURS_CANDIDATES:
            return self.try_pairs(self.knn_pairs(sources, k_arr))
        cand = np.flatnonzero(self.alive)
        return self._accepted(sources, k_arr, cand, np.full(len(sources), len(cand)))

    def connect_all(self, k: np.ndarray | int) -> int:
        """Build step: every resident node connects to its k nearest (the neighbour rule);
        under the candidate rule that is the union of the k-nearest pairs, each checked once."""
        nodes = np.flatnonzero(self.alive)
        kk = k if np.isscalar(k) else np.asarray(k)[nodes]
        return self.connect_nodes(nodes, kk)

    def insert_and_connect(self, cells: np.ndarray, k: np.ndarray | int,
                           extra_pairs: np.ndarray | None = None) -> np.ndarray:
        """Insert nodes one at a time, each linked to its k nearest among the nodes so far.

        The j-th new node's candidates are the nodes resident before the batch plus the
        batch's earlier members, exactly as inserting one by one; all pairs are then
        collision-checked in one batch.
        """
        cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        if len(cells) == 0:
            return np.empty(0, dtype=np.int64)
        k_arr = np.ascontiguousarray(np.broadcast_to(np.asarray(k, dtype=np.int64),
                                                     (len(cells),)))
        old_idx = np.flatnonzero(self.alive)
        new = self.add_nodes(cells)
        if self.neighbours == NEIGHBOURS_ACCEPTED:
            self._accepted(new, k_arr, np.concatenate([old_idx, new]),
                           len(old_idx) + np.arange(len(new)))
            if extra_pairs is not None and len(extra_pairs):
                self.try_pairs(extra_pairs)
            return new
        old_pts = self._cells[old_idx].astype(np.float64)
        pairs = incremental_knn_pairs(old_pts, old_idx, cells.astype(np.float64), new, k_arr)
        if extra_pairs is not None and len(extra_pairs):
            pairs = np.concatenate([pairs, np.asarray(extra_pairs, dtype=np.int64).reshape(-1, 2)])
        self.try_pairs(pairs)
        return new

    # ------------------------------------------------------------------ search
    def _graph(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self._csr is None:
            n = self.n
            self._coords = self._cells[:n].astype(np.float64)  # for the A* heuristic
            self._csr = build_csr(n, np.ascontiguousarray(self.edge_array()), self._cells)
        return self._csr

    def query(self, s: int, t: int) -> Query:
        """Shortest roadmap path between two node indices by graph A*."""
        if s == t:
            return Query(np.array([s]), self._cells[[s]].copy(), 0.0, 0)
        indptr, indices, weights = self._graph()
        path, length, exp = graph_astar(indptr, indices, weights, self._coords, s, t)
        return Query(path, self._cells[path].copy(), float(length), int(exp))

    def components(self) -> np.ndarray:
        """(n,) component label of every node (retired nodes are singletons)."""
        return component_labels(self.n, np.ascontiguousarray(self.edge_array()))
