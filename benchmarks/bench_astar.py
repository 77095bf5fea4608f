"""Grid A* vs scipy.sparse.csgraph.dijkstra (single source) on the same grid graph.

100 random start/goal pairs on 96x128 `maze` and `rooms` maps; the graph (8-connected, no
corner cutting, costs 1 and sqrt 2) is built once outside the timing.
"""

from __future__ import annotations

import math
import statistics
import time

import numpy as np
from _common import report
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from mira.grid.families import generate_map
from mira.planners.geometry.astar_grid import astar
from mira.warmup import warm_up


def grid_graph(free: np.ndarray) -> csr_matrix:
    """The 8-connected no-corner-cutting grid graph as a sparse matrix."""
    h, w = free.shape
    idx = np.arange(h * w).reshape(h, w)
    rows, cols, vals = [], [], []
    for dr, dc in [(0, 1), (1, 0), (1, 1), (1, -1), (0, -1), (-1, 0), (-1, -1), (-1, 1)]:
        r0, r1 = max(0, -dr), h - max(0, dr)
        c0, c1 = max(0, -dc), w - max(0, dc)
        src = free[r0:r1, c0:c1] & free[r0 + dr:r1 + dr, c0 + dc:c1 + dc]
        if dr and dc:
            src &= free[r0 + dr:r1 + dr, c0:c1] & free[r0:r1, c0 + dc:c1 + dc]
        a = idx[r0:r1, c0:c1][src]
        b = idx[r0 + dr:r1 + dr, c0 + dc:c1 + dc][src]
        rows.append(a)
        cols.append(b)
        vals.append(np.full(len(a), math.sqrt(2) if dr and dc else 1.0))
    return csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(h * w, h * w))


def main() -> None:
    """Median per-query time of both on both maps, and the ratio."""
    warm_up()
    rows = []
    for family in ("maze", "rooms"):
        grid = generate_map(family, seed=0).grid
        graph = grid_graph(grid.free)
        cells = np.argwhere(grid.largest_component_mask())
        rng = np.random.default_rng(1)
        pairs = [(tuple(cells[i]), tuple(cells[j]))
                 for i, j in rng.integers(0, len(cells), (100, 2))]
        t_astar, t_dij = [], []
        w = grid.width
        for s, t in pairs:
            t0 = time.perf_counter()
            res = astar(grid.free, s, t)
            t1 = time.perf_counter()
            dist = dijkstra(graph, directed=True, indices=s[0] * w + s[1])
            t2 = time.perf_counter()
            assert math.isclose(res.length, dist[t[0] * w + t[1]], rel_tol=1e-9)
            t_astar.append(t1 - t0)
            t_dij.append(t2 - t1)
        ma, md = statistics.median(t_astar), statistics.median(t_dij)
        rows.append({"map": f"{family} 96x128", "pairs": len(pairs),
                     "astar_median_ms": 1e3 * ma, "dijkstra_median_ms": 1e3 * md,
                     "astar_time_over_dijkstra": ma / md})
    report("astar_vs_scipy_dijkstra", rows,
           notes="every A* length equals Dijkstra's; goal: astar_time_over_dijkstra <= 1.0")


if __name__ == "__main__":
    main()
