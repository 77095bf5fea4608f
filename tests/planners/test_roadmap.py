"""The shared roadmap: memoised, counted checks; kNN insertion; graph A*; retirement."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from mira.grid.occupancy import OccupancyGrid
from mira.planners.geometry.collision import segment_free
from mira.planners.graph.roadmap import Roadmap, graph_astar


def _grid(h=30, w=40, seed=0, density=0.1):
    free = np.random.default_rng(seed).random((h, w)) >= density
    return OccupancyGrid(free)


def _random_cells(grid, n, seed):
    cells = np.argwhere(grid.free)
    pick = np.random.default_rng(seed).choice(len(cells), n, replace=False)
    return cells[pick]


def test_each_pair_is_checked_once_and_edges_are_free():
    grid = _grid()
    rm = Roadmap(grid)
    rm.add_nodes(_random_cells(grid, 60, 1))
    rm.connect_all(6)
    checks = rm.collision_checks
    assert checks > 0
    rm.connect_all(6)
    assert rm.collision_checks == checks, "already-tested pairs are not checked again"
    for a, b in rm.edge_array():
        assert segment_free(grid.free, *rm.cells[a], *rm.cells[b])


def test_insert_and_connect_matches_one_at_a_time():
    grid = _grid(seed=3)
    cells = _random_cells(grid, 50, 2)
    base, extra = cells[:40], cells[40:]
    a = Roadmap(grid)
    a.add_nodes(base)
    a.connect_all(5)
    a.insert_and_connect(extra, 5)
    b = Roadmap(grid)
    b.add_nodes(base)
    b.connect_all(5)
    for cell in extra:
        (i,) = b.add_nodes(cell[None, :])
        b.try_pairs(b.knn_pairs(np.array([i]), 5))
    key = lambda e: {tuple(sorted(x)) for x in e.tolist()}  # noqa: E731
    assert key(a.edge_array()) == key(b.edge_array())


@given(st.integers(2, 40), st.integers(0, 2**31 - 1))
@settings(max_examples=60)
def test_graph_astar_lengths_equal_dijkstra(n, seed):
    rng = np.random.default_rng(seed)
    coords = rng.integers(0, 50, (n, 2)).astype(np.float64)
    m = rng.integers(0, 4 * n)
    a, b = rng.integers(0, n, m), rng.integers(0, n, m)
    keep = a != b
    a, b = a[keep], b[keep]
    w = np.hypot(*(coords[a] - coords[b]).T) + 1e-9
    # keep the minimum weight per pair, as a roadmap never holds parallel edges
    dense = np.full((n, n), np.inf)
    for x, y, ww in zip(np.r_[a, b], np.r_[b, a], np.r_[w, w], strict=True):
        dense[x, y] = min(dense[x, y], ww)
    xs, ys = np.nonzero(np.isfinite(dense))
    g = csr_matrix((dense[xs, ys], (xs, ys)), shape=(n, n))
    g.sort_indices()
    s, t = 0, n - 1
    path, length, exp = graph_astar(g.indptr.astype(np.int64), g.indices.astype(np.int64),
                                    g.data, coords, s, t)
    ref = dijkstra(g, indices=s)[t]
    if math.isinf(ref):
        assert len(path) == 0
    else:
        assert math.isclose(length, ref, rel_tol=1e-9)
        assert path[0] == s and path[-1] == t and exp >= len(path)


def test_query_components_and_retire():
    free = np.ones((10, 21), dtype=bool)
    free[:, 10] = False
    grid = OccupancyGrid(free)
    rm = Roadmap(grid)
    rm.add_nodes(np.array([[5, 2], [5, 6], [5, 14], [5, 18], [2, 8]]))
    rm.connect_all(4)
    comp = rm.components()
    assert comp[0] == comp[1] != comp[2] == comp[3]
    assert not rm.query(0, 3).success
    q = rm.query(0, 1)
    assert q.success and q.cells.tolist() == [[5, 2], [5, 6]]
    assert rm.retire_nodes(np.array([1])) == 1
    assert rm.resident == 4 and rm.resident_max == 5
    assert all(1 not in e for e in rm.edge_array().tolist())
    assert rm.index_of((5, 6)) is None


def test_add_nodes_keeps_input_order_and_reuses_resident_cells():
    grid = OccupancyGrid(np.ones((8, 8), dtype=bool))
    rm = Roadmap(grid, capacity=2)
    first = rm.add_nodes(np.array([[1, 1], [2, 2]]))
    ids = rm.add_nodes(np.array([[3, 3], [1, 1], [3, 3], [4, 4], [2, 2]]))
    assert first.tolist() == [0, 1]
    assert ids.tolist() == [2, 0, 2, 3, 1]
    assert rm.cells.tolist() == [[1, 1], [2, 2], [3, 3], [4, 4]]
    assert rm.resident == 4 and rm.resident_max == 4
    rm.retire_nodes(np.array([0]))
    assert rm.add_nodes(np.array([[1, 1]])).tolist() == [4]  # a retired cell is a new node


def test_add_nodes_rejects_cells_outside_the_grid():
    rm = Roadmap(OccupancyGrid(np.ones((4, 4), dtype=bool)))
    with pytest.raises(IndexError):
        rm.add_nodes(np.array([[0, 4]]))


# --- the accepted reading of "k nearest" (docs/fidelity.md F1: an override, not the default)


def _first_k_visible(grid, cells, v, cand, k, max_scan=0):
    """Brute force: v's nearest candidates (stable distance order) until k are visible."""
    d = [float(((cells[u] - cells[v]) ** 2).sum()) for u in cand]
    got, seen, out = 0, 0, set()
    for o in np.argsort(d, kind="stable"):
        u = int(cand[o])
        if u == v:
            continue
        if max_scan and seen >= max_scan:
            break
        seen += 1
        if segment_free(grid.free, *cells[u], *cells[v]):
            out.add(tuple(sorted((u, v))))
            got += 1
            if got >= k:
                break
    return out


@given(st.integers(0, 2**31 - 1), st.integers(1, 8), st.sampled_from([0, 3, 12]))
@settings(max_examples=40, deadline=None)
def test_accepted_build_gives_each_node_its_first_k_visible_neighbours(seed, k, max_scan):
    grid = _grid(seed=seed % 7, density=0.25)
    cells = _random_cells(grid, 45, seed)
    rm = Roadmap(grid, neighbours="accepted", max_scan=max_scan)
    rm.add_nodes(cells)
    rm.connect_all(k)
    expect = set()
    for v in range(rm.n):
        expect |= _first_k_visible(grid, rm.cells, v, np.arange(rm.n), k, max_scan)
    assert {tuple(e) for e in rm.edge_array().tolist()} == expect
    assert rm.collision_checks == len(np.unique(rm._tested))  # every pair at most once


def test_accepted_insertion_matches_one_at_a_time_and_reuses_tested_pairs():
    grid = _grid(seed=4, density=0.25)
    cells = _random_cells(grid, 60, 5)
    rm = Roadmap(grid, neighbours="accepted")
    rm.add_nodes(cells[:40])
    rm.connect_all(4)
    before = {tuple(e) for e in rm.edge_array().tolist()}
    checks = rm.collision_checks
    rm.connect_all(4)  # every build pair is remembered: nothing new to check or add
    assert rm.collision_checks == checks
    assert {tuple(e) for e in rm.edge_array().tolist()} == before
    new = rm.insert_and_connect(cells[40:], np.full(20, 4))
    expect = set(before)
    for j, v in enumerate(new):
        expect |= _first_k_visible(grid, rm.cells, int(v), np.r_[np.arange(40), new[:j]], 4)
    assert {tuple(e) for e in rm.edge_array().tolist()} == expect


def test_accepted_rule_connects_at_least_as_many_pairs_as_candidates():
    grid = _grid(seed=2, density=0.3)
    cells = _random_cells(grid, 80, 9)
    edges = {}
    for rule in ("candidates", "accepted"):
        rm = Roadmap(grid, neighbours=rule)
        rm.add_nodes(cells)
        rm.connect_all(5)
        edges[rule] = {tuple(e) for e in rm.edge_array().tolist()}
    # a node's first 5 candidates that are free are among its first 5 visible nodes
    assert edges["candidates"] <= edges["accepted"]
    with pytest.raises(ValueError, match="neighbours"):
        Roadmap(grid, neighbours="visible")
