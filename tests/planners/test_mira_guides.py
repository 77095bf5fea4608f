"""MIRA-PRM guides: coarse A* guides, the fine fallback, samples and supercover cells."""

import math

import numpy as np
import pytest

from mira.grid.occupancy import OccupancyGrid
from mira.planners.geometry.collision import polyline_length, supercover_cells
from mira.planners.mira_prm.guides import (
    Guide,
    coarse_free,
    coarse_map,
    guide_cells,
    guide_samples,
    leg_counts,
    leg_guide,
    mission_guides,
)


def _grid(free: np.ndarray) -> OccupancyGrid:
    return OccupancyGrid(free)


def _guide(points) -> Guide:
    poly = np.asarray(points, dtype=np.int64)
    return Guide(polyline=poly, length=polyline_length(poly), coarse=True)


def _wall_grid(gap: bool) -> OccupancyGrid:
    """12x12 open grid with a wall on row 5; a one-cell gap at column 6 when `gap`."""
    free = np.ones((12, 12), dtype=bool)
    free[5, :] = False
    if gap:
        free[5, 6] = True
    return _grid(free)


def _no_consecutive_duplicates(poly: np.ndarray) -> bool:
    return bool(np.all(np.any(poly[1:] != poly[:-1], axis=1)))


def test_open_grid_gives_coarse_guide_from_s_to_t():
    grid = _grid(np.ones((20, 24), dtype=bool))
    s, t = (2, 3), (15, 20)
    guide = leg_guide(grid, s, t)
    assert guide.feasible and guide.coarse
    assert tuple(guide.polyline[0]) == s and tuple(guide.polyline[-1]) == t
    assert guide.polyline.dtype == np.int64 and guide.polyline.shape[1] == 2
    assert _no_consecutive_duplicates(guide.polyline)
    assert guide.length == pytest.approx(polyline_length(guide.polyline))
    assert guide.length >= math.dist(s, t) - 1e-9
    assert grid.free[guide.polyline[:, 0], guide.polyline[:, 1]].all()


def test_one_cell_corridor_falls_back_to_fine_astar():
    grid = _wall_grid(gap=True)
    assert not coarse_free(grid.free)[2, 3], "the coarse grid cannot see the 1-cell gap"
    s, t = (1, 2), (10, 9)
    guide = leg_guide(grid, s, t)
    assert guide.feasible and not guide.coarse
    assert tuple(guide.polyline[0]) == s and tuple(guide.polyline[-1]) == t
    assert (5, 6) in {tuple(x) for x in guide.polyline.tolist()}
    steps = np.abs(np.diff(guide.polyline, axis=0)).max(axis=1)
    assert np.all(steps == 1), "fine fallback = the 8-connected A* cells"


def test_disconnected_leg_is_infeasible():
    grid = _wall_grid(gap=False)
    guide = leg_guide(grid, (1, 2), (10, 9))
    assert not guide.feasible
    assert guide.polyline.shape == (0, 2) and math.isinf(guide.length)
    assert guide_samples(guide, 2.0).shape == (0, 2)
    assert guide_cells(guide).shape == (0, 2)


def test_blocked_endpoint_is_infeasible():
    grid = _wall_grid(gap=False)
    assert not leg_guide(grid, (5, 3), (10, 9)).feasible


def test_same_pose_leg_is_a_single_point():
    grid = _grid(np.ones((8, 8), dtype=bool))
    guide = leg_guide(grid, (3, 4), (3, 4))
    assert guide.feasible and guide.length == 0.0
    assert guide_samples(guide, 2.0).tolist() == [[3, 4]]


def test_mission_guides_one_per_leg_and_deterministic():
    free = np.ones((24, 32), dtype=bool)
    free[10, 4:28] = False
    grid = _grid(free)
    poses = np.array([[2, 2], [20, 30], [3, 29], [22, 1]])
    guides = mission_guides(grid, poses)
    assert len(guides) == 3
    for j, guide in enumerate(guides):
        assert guide.feasible
        assert tuple(guide.polyline[0]) == tuple(poses[j])
        assert tuple(guide.polyline[-1]) == tuple(poses[j + 1])
    again = mission_guides(_grid(free), poses)
    for a, b in zip(guides, again, strict=True):
        assert np.array_equal(a.polyline, b.polyline) and a.length == b.length


def test_coarse_free_is_conservative():
    free = np.ones((4, 4), dtype=bool)
    free[1, 1] = False
    assert coarse_free(free).tolist() == [[False, True], [True, True]]
    odd = coarse_free(np.ones((5, 5), dtype=bool))
    assert odd.shape == (3, 3)
    assert odd[:2, :2].all() and not odd[2, :].any() and not odd[:, 2].any()
    assert coarse_free(np.ones((6, 6), dtype=bool), factor=3).all()


def test_coarse_cell_maps_to_largest_clearance_then_lowest_index():
    cmap = coarse_map(_grid(np.ones((4, 4), dtype=bool)))
    assert cmap.best[0, 0].tolist() == [1, 1]  # the only clearance-2 cell of the block
    assert cmap.best[1, 1].tolist() == [2, 2]
    strip = coarse_map(_grid(np.ones((2, 4), dtype=bool)))  # every cell has clearance 1: ties
    assert strip.best[0, 0].tolist() == [0, 0] and strip.best[0, 1].tolist() == [0, 2]
    free = np.ones((4, 4), dtype=bool)
    free[1, 1] = False
    assert coarse_map(_grid(free)).best[0, 0].tolist() != [1, 1], "never a blocked cell"


def test_samples_exclude_endpoints_and_follow_spacing():
    guide = _guide([[5, 2], [5, 30]])
    samples = guide_samples(guide, 4.0)
    assert samples.tolist() == [[5, c] for c in range(6, 30, 4)]
    bent = _guide([[0, 0], [0, 10], [10, 10]])
    samples = guide_samples(bent, 3.0)
    assert len(samples) == 6  # arc positions 3, 6, ..., 18 (20 excluded)
    ends = {(0, 0), (10, 10)}
    assert not ends & {tuple(x) for x in samples.tolist()}
    assert [tuple(x) for x in samples.tolist()] == [(0, 3), (0, 6), (0, 9), (2, 10), (5, 10),
                                                    (8, 10)]


def test_samples_of_a_real_guide_are_spaced():
    grid = _grid(np.ones((30, 40), dtype=bool))
    guide = leg_guide(grid, (3, 3), (26, 36))
    spacing = 5.0
    samples = guide_samples(guide, spacing)
    assert len(samples) == math.ceil(guide.length / spacing) - 1
    gaps = np.linalg.norm(np.diff(samples.astype(float), axis=0), axis=1)
    assert np.all(gaps > spacing - 2.0) and np.all(gaps < spacing + 2.0)


def test_short_leg_uses_the_midpoint():
    assert guide_samples(_guide([[0, 0], [0, 4]]), 10.0).tolist() == [[0, 2]]
    assert guide_samples(_guide([[0, 0], [0, 4], [4, 4]]), 8.0).tolist() == [[0, 4]]
    grid = _grid(np.ones((10, 10), dtype=bool))
    short = leg_guide(grid, (4, 4), (4, 6))
    assert len(guide_samples(short, 10.0)) == 1


def test_samples_reject_bad_spacing():
    with pytest.raises(ValueError):
        guide_samples(_guide([[0, 0], [0, 4]]), 0.0)


def _loop_cells(poly: np.ndarray) -> set[tuple[int, int]]:
    out = set()
    for a, b in zip(poly[:-1], poly[1:], strict=True):
        out |= {tuple(x) for x in supercover_cells(*map(int, a), *map(int, b)).tolist()}
    return out


def test_guide_cells_equal_the_supercover_union():
    rng = np.random.default_rng(7)
    for _ in range(60):
        n = int(rng.integers(2, 8))
        step = int(rng.choice([2, 4, 15]))  # short (vectorised) and long (walk) segments
        poly = np.cumsum(rng.integers(-step, step + 1, size=(n, 2)), axis=0) + 50
        cells = guide_cells(_guide(poly))
        assert {tuple(x) for x in cells.tolist()} == _loop_cells(poly)
        assert len(np.unique(cells, axis=0)) == len(cells)


def test_leg_counts_count_each_leg_once():
    loop = _guide([[1, 1], [1, 6], [1, 1]])  # revisits its cells: still one leg
    other = _guide([[1, 3], [4, 3]])
    counts = leg_counts([loop, other, Guide(np.empty((0, 2), np.int64), math.inf, False)],
                        (6, 8))
    assert counts[1, 2] == 1 and counts[1, 3] == 2 and counts[3, 3] == 1 and counts[5, 5] == 0
    assert counts.sum() == len(guide_cells(loop)) + len(guide_cells(other))
