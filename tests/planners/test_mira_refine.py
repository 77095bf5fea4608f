"""MIRA-PRM EvidenceAlignedRefine (spec 7.4): bridges, sparse, separated, distributed, snapping."""

import math

import numpy as np
import pytest

from mira.grid.occupancy import OccupancyGrid
from mira.planners.mira_prm.diagnose import Diagnosis, diagnose, point_polyline_distance
from mira.planners.mira_prm.refine import (
    KINDS,
    RefineConfig,
    evidence_aligned_refine,
    snap,
    snap_with_mask,
)

H, W = 21, 41
GUIDE = np.array([[10, 2], [10, 38]], dtype=np.int64)  # length 36 along row 10


def _open_grid() -> OccupancyGrid:
    return OccupancyGrid(np.ones((H, W), dtype=bool))


def _door_grid() -> OccupancyGrid:
    free = np.ones((H, W), dtype=bool)
    free[:, 20] = False
    free[9:12, 20] = True  # a 3-cell door on the guide's row
    return OccupancyGrid(free)


def _samples(step: int = 2) -> np.ndarray:
    cols = np.arange(2 + step, 38, step)
    return np.stack([np.full_like(cols, 10), cols], axis=1).astype(np.int64)


def _diag(samples, nodes, h, *, success=True, raw_path=None, raw_length=36.0, guide_length=36.0):
    return diagnose(samples, nodes, h, success=success, raw_path=raw_path, raw_length=raw_length,
                    guide_length=guide_length, expansions=0, n_nodes=len(nodes))


def _check_valid(grid, placement, nodes, budget):
    cells = placement.cells
    assert cells.dtype == np.int64 and cells.shape == (len(placement.kinds), 2)
    assert placement.bridge_links.shape == (len(cells), 2)
    assert len(cells) <= min(budget, RefineConfig().b_batch)
    assert set(placement.kinds) <= set(KINDS)
    if len(cells):
        assert grid.free[cells[:, 0], cells[:, 1]].all()
        assert len({tuple(c) for c in cells.tolist()}) == len(cells)
    existing = {tuple(c) for c in np.rint(nodes).astype(int).tolist()}
    assert not existing & {tuple(c) for c in cells.tolist()}


def _pairwise_min(cells):
    d = np.hypot(*(cells[:, None, :] - cells[None, :, :]).transpose(2, 0, 1))
    d[np.arange(len(cells)), np.arange(len(cells))] = np.inf
    return d.min() if len(cells) > 1 else np.inf


def _node_dist(cells, nodes):
    return np.hypot(*(cells[:, None, :] - nodes[None, :, :]).transpose(2, 0, 1)).min(axis=1)


# ---------------------------------------------------------------------------------- bridges

A_NODES = np.array([[10, 2], [8, 4], [12, 5]], dtype=np.float64)  # s = node 0
B_NODES = np.array([[10, 38], [8, 36], [12, 35]], dtype=np.float64)  # t = node 3
TWO_COMP = np.vstack([A_NODES, B_NODES])
COMP = np.array([0, 0, 0, 1, 1, 1], dtype=np.int64)


def _bridge(budget, seed, guide=GUIDE, samples=None):
    grid = _door_grid()
    samples = _samples() if samples is None else samples
    d = _diag(samples, TWO_COMP, 4.0, success=False, raw_length=math.inf)
    return grid, evidence_aligned_refine(grid, d, samples, guide, TWO_COMP, COMP, 0, 3, 4.0,
                                         budget, np.random.default_rng(seed))


def test_bridge_anchors_on_gap_arc_and_deterministic():
    grid, p = _bridge(20, 0)
    _check_valid(grid, p, TWO_COMP, 20)
    # last A-supported sample is col 8, first B-supported is col 32 -> gap arc cols 8..32;
    # ceil(24 / 2) + 1 = 13 anchors, capped at b = 8
    assert p.kinds == ("bridge",) * 8
    assert np.all(np.abs(p.cells[:, 0] - 10) <= 1)
    assert p.cells[:, 1].min() >= 7 and p.cells[:, 1].max() <= 33
    assert np.all(np.diff(p.cells[:, 1]) > 0)  # evenly spread from A's side to B's side
    for seed in (1, 2, 99):
        _, q = _bridge(20, seed)
        np.testing.assert_array_equal(p.cells, q.cells)
        np.testing.assert_array_equal(p.bridge_links, q.bridge_links)


def test_bridge_links_are_nearest_nodes_of_each_component():
    _, p = _bridge(3, 0)
    assert len(p) == 3
    for cell, (ia, ib) in zip(p.cells, p.bridge_links, strict=True):
        assert COMP[ia] == 0 and COMP[ib] == 1
        assert ia == np.argmin(np.hypot(*(A_NODES - cell).T))
        assert ib == 3 + np.argmin(np.hypot(*(B_NODES - cell).T))


def test_bridge_fallback_without_guide():
    empty = np.zeros((0, 2), dtype=np.int64)
    grid, p = _bridge(8, 0, guide=empty, samples=empty)
    _check_valid(grid, p, TWO_COMP, 8)
    assert p.kinds == ("bridge",) * 8
    # closest A-B pair: (12, 5) - (12, 35); points on that segment, spread along it
    assert np.all(np.abs(p.cells[:, 0] - 12) <= 1)
    assert p.cells[:, 1].min() >= 5 and p.cells[:, 1].max() <= 35
    _, q = _bridge(8, 5, guide=empty, samples=empty)
    np.testing.assert_array_equal(p.cells, q.cells)


# ----------------------------------------------------------------------------------- sparse

def test_sparse_regions_where_nodes_are_far_with_nms():
    grid, h = _open_grid(), 4.0
    nodes = np.array([[10, 2], [10, 38], [10, 8], [10, 14]], dtype=np.float64)
    samples = _samples(step=1)
    path = nodes[[0, 2, 3, 1]]
    d = _diag(samples, nodes, h, raw_path=path)
    assert d.unsupported_fraction >= 0.15 and d.detour < 0.15 and d.deviation < 1.0
    p = evidence_aligned_refine(grid, d, samples, GUIDE, nodes, np.zeros(4, np.int64), 0, 1, h,
                                20, np.random.default_rng(0))
    _check_valid(grid, p, nodes, 20)
    assert len(p) >= 3 and set(p.kinds) == {"sparse"}
    assert np.all(p.bridge_links == -1)
    # picks lie in the unsupported stretch (cols 19..33) and respect NMS h/2
    assert p.cells[:, 1].min() >= 17 and p.cells[:, 1].max() <= 34
    assert _pairwise_min(p.cells) >= h / 2
    assert _node_dist(p.cells, nodes).min() >= h / 2
    # the most unsupported sample (col 26, snapped) comes first
    assert abs(p.cells[0, 1] - 26) <= 1
    q = evidence_aligned_refine(grid, d, samples, GUIDE, nodes, np.zeros(4, np.int64), 0, 1, h,
                                20, np.random.default_rng(7))
    np.testing.assert_array_equal(p.cells, q.cells)


# -------------------------------------------------------------------------------- deviation

def test_separated_regions_when_path_leaves_the_guide():
    grid, h = _open_grid(), 4.0
    nodes = np.array([[10, c] for c in range(2, 39, 6)], dtype=np.float64)
    samples = _samples(step=1)
    path = np.array([[10, 2], [16, 5], [16, 35], [10, 38]], dtype=np.float64)
    d = _diag(samples, nodes, h, raw_path=path, raw_length=44.0, guide_length=44.0)
    assert d.unsupported_fraction == 0 and not d.severe and d.detour == 0
    assert d.deviation >= 1.0
    comp = np.zeros(len(nodes), np.int64)
    p = evidence_aligned_refine(grid, d, samples, GUIDE, nodes, comp, 0, len(nodes) - 1, h, 8,
                                np.random.default_rng(0))
    _check_valid(grid, p, nodes, 8)
    assert len(p) >= 3 and set(p.kinds) == {"separated"}
    assert np.all(point_polyline_distance(p.cells, path) > h - 1.5)  # snapping moves <= sqrt 2
    assert _pairwise_min(p.cells) >= h / 2
    assert _node_dist(p.cells, nodes).min() >= h / 2


# ----------------------------------------------------------------------------------- detour

def _detour_diag(k: int) -> Diagnosis:
    z = np.zeros(k)
    return Diagnosis(support=0.2, unsupported_fraction=0.0, support_excess=0.0, severe=False,
                     detour=0.5, deviation=0.1, search_load=0.1, score=0.4, delta=z,
                     path_dist=z, success=True, raw_length=54.0)


DETOUR_NODES = np.array([[10, 2], [10, 38], [10, 22]], dtype=np.float64)


def _detour(seed, budget=8, diag=None):
    grid, h, samples = _open_grid(), 8.0, _samples()
    diag = _detour_diag(len(samples)) if diag is None else diag
    p = evidence_aligned_refine(grid, diag, samples, GUIDE, DETOUR_NODES, np.zeros(3, np.int64),
                                0, 1, h, budget, np.random.default_rng(seed))
    return grid, p


def test_detour_distributed_uses_rng_and_drops_near_nodes():
    results = []
    for seed in range(6):
        grid, p = _detour(seed)
        _check_valid(grid, p, DETOUR_NODES, 8)
        assert set(p.kinds) <= {"distributed"} and len(p) >= 4
        assert _node_dist(p.cells, DETOUR_NODES).min() >= 0.5 * 8.0
        # the position at arc fraction 9/16 (col 22.25) sits on node (10, 22): always dropped
        assert len(p) < 8
        # shifts are at most h/4 = 2 along the normal, plus one snapping step
        assert np.all(np.abs(p.cells[:, 0] - 10) <= 3)
        results.append({tuple(c) for c in p.cells.tolist()})
    assert len({frozenset(r) for r in results}) > 1
    _, again = _detour(3)
    assert {tuple(c) for c in again.cells.tolist()} == results[3]


def test_fallback_to_distributed_when_no_trigger_active():
    samples = _samples()
    z = np.zeros(len(samples))
    quiet = Diagnosis(0.1, 0.0, 0.0, False, 0.0, 0.0, 0.9, 0.36, z, z, True, 36.0)
    grid, p = _detour(0, diag=quiet)
    _check_valid(grid, p, DETOUR_NODES, 8)
    assert len(p) >= 1 and set(p.kinds) == {"distributed"}


def test_budget_limits():
    for budget in (0, -3):
        _, p = _detour(0, budget=budget)
        assert len(p) == 0 and p.cells.shape == (0, 2) and p.kinds == ()
    _, p = _bridge(2, 0)
    assert len(p) == 2
    _, p = _detour(0, budget=2)
    assert len(p) <= 2


def test_random_cases_always_valid():
    for seed in range(30):
        rng = np.random.default_rng(seed)
        free = rng.random((18, 24)) > 0.3
        free[0, 0] = True
        grid = OccupancyGrid(free)
        fr = np.argwhere(grid.free)
        nodes = fr[rng.choice(len(fr), size=rng.integers(2, 12), replace=False)].astype(float)
        comp = rng.integers(0, 2, size=len(nodes))
        guide = np.array([nodes[0], rng.integers(-2, 26, size=2), nodes[1]]).astype(np.int64)
        samples = rng.integers(0, 18, size=(rng.integers(0, 10), 2))
        h = float(rng.uniform(1.5, 6.0))
        success = bool(comp[0] == comp[1]) and bool(rng.random() < 0.7)
        d = diagnose(samples, nodes, h, success=success, raw_path=guide if success else None,
                     raw_length=float(rng.uniform(5, 40)), guide_length=10.0, expansions=5,
                     n_nodes=len(nodes))
        budget = int(rng.integers(0, 12))
        p = evidence_aligned_refine(grid, d, samples, guide, nodes, comp, 0, 1, h, budget, rng)
        _check_valid(grid, p, nodes, budget)


# ------------------------------------------------------------------------------------- snap

def test_snap_picks_max_clearance_of_3x3():
    grid = OccupancyGrid(np.ones((7, 7), dtype=bool))
    np.testing.assert_array_equal(snap(grid, np.array([[3, 3], [1, 1], [0, 6]])),
                                  [[3, 3], [2, 2], [1, 5]])
    # a 1-row corridor: all three candidates tie at clearance 1 -> lowest row-major index
    corridor = np.zeros((5, 9), dtype=bool)
    corridor[2, :] = True
    np.testing.assert_array_equal(snap(OccupancyGrid(corridor), np.array([[2, 4], [1, 4]])),
                                  [[2, 3], [2, 3]])


def test_snap_matches_brute_force_and_drops_blocked():
    rng = np.random.default_rng(3)
    grid = OccupancyGrid(rng.random((12, 15)) > 0.45)
    pos = rng.uniform(-3, 17, size=(60, 2))
    snapped, keep = snap_with_mask(grid, pos)
    for (r0, c0), cell, ok in zip(pos, snapped, keep, strict=True):
        r0 = int(np.clip(np.rint(r0), 0, 11))
        c0 = int(np.clip(np.rint(c0), 0, 14))
        best, best_c = None, -1.0
        for r in range(r0 - 1, r0 + 2):
            for c in range(c0 - 1, c0 + 2):
                if grid.is_free(r, c) and grid.clearance[r, c] > best_c:
                    best, best_c = (r, c), grid.clearance[r, c]
        assert ok == (best is not None)
        if ok:
            assert tuple(cell) == best
    blocked = np.zeros((6, 6), dtype=bool)
    blocked[5, 5] = True
    g = OccupancyGrid(blocked)
    assert snap(g, np.array([[1, 1], [4, 4], [9, 9]])).tolist() == [[5, 5], [5, 5]]


@pytest.mark.parametrize("budget", [1, 5, 8])
def test_bridge_never_exceeds_budget(budget):
    grid, p = _bridge(budget, 0)
    _check_valid(grid, p, TWO_COMP, budget)
    assert len(p) == budget
