"""Compile (or load from numba's cache) every jitted kernel before anything is timed."""

from __future__ import annotations

import numpy as np

from mira.astar_grid import astar_search
from mira.geometry import greedy_shortcut, pairs_free, segments_free, supercover_cells
from mira.planners import kernels as K
from mira.planners.roadmap import graph_astar


def warm_up() -> None:
    """Call each compiled kernel once on a tiny grid so later timings exclude JIT/cache load."""
    free = np.ones((4, 4), dtype=np.bool_)
    free.setflags(write=False)  # grids are read-only; numba types them apart from writable ones
    seg = np.array([[0, 0, 3, 3]], dtype=np.int64)
    segments_free(free, seg)
    pairs_free(free, seg[:, :2].copy(), np.array([[0, 0]], dtype=np.int64))
    supercover_cells(0, 0, 3, 2)
    path, _ = astar_search(free, 0, 0, 3, 3)
    greedy_shortcut(free, path)
    coords = np.array([[0.0, 0.0], [1.0, 1.0]])
    K.nearest_distance(coords, coords)
    K.nearest_index(coords, coords)
    K.polyline_distance(coords, coords)
    K.component_labels(2, np.array([[0, 1]], dtype=np.int64))
    cum = K.cumulative_arc(coords)
    K.points_at_arc(coords, cum, np.array([0.5]))
    K.project_arc(coords, cum, coords)
    clearance = np.ones((4, 4))
    clearance.setflags(write=False)
    K.snap_cells(free, clearance, coords)
    ids = np.array([0, 1], dtype=np.int64)
    K.incremental_knn_pairs(coords, ids, coords, ids + 2, ids + 1)
    graph_astar(np.array([0, 1, 2], dtype=np.int64), np.array([1, 0], dtype=np.int64),
                np.array([1.0, 1.0]), coords, 0, 1)
