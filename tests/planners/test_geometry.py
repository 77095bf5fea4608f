"""The planners' supercover traversal and batched checks against a brute-force reference."""

import numpy as np
from _brute import brute_cells, brute_segment_free
from hypothesis import given, settings
from hypothesis import strategies as st

from mira.planners.geometry.collision import (
    dedupe_consecutive,
    greedy_shortcut,
    pairs_free,
    polyline_length,
    segment_free,
    segments_free,
    supercover_cells,
)

coord = st.integers(-3, 14)


@st.composite
def grids(draw, max_h=12, max_w=12):
    h = draw(st.integers(1, max_h))
    w = draw(st.integers(1, max_w))
    density = draw(st.floats(0.0, 0.5))
    seed = draw(st.integers(0, 2**31 - 1))
    return np.random.default_rng(seed).random((h, w)) >= density


@given(coord, coord, coord, coord)
@settings(max_examples=400)
def test_supercover_cells_equal_brute_force(r0, c0, r1, c1):
    cells = supercover_cells(r0, c0, r1, c1)
    got = {tuple(x) for x in cells.tolist()}
    assert got == brute_cells(r0, c0, r1, c1)
    assert len(got) == len(cells), "the walk visits each cell once"
    assert tuple(cells[0]) == (r0, c0) and tuple(cells[-1]) == (r1, c1)


@given(grids(), st.data())
@settings(max_examples=300)
def test_segment_free_equals_brute_force(free, data):
    h, w = free.shape
    r0, r1 = data.draw(st.integers(0, h - 1)), data.draw(st.integers(0, h - 1))
    c0, c1 = data.draw(st.integers(0, w - 1)), data.draw(st.integers(0, w - 1))
    assert segment_free(free, r0, c0, r1, c1) == brute_segment_free(free, r0, c0, r1, c1)
    assert segment_free(free, r0, c0, r1, c1) == segment_free(free, r1, c1, r0, c0)


def test_diagonal_step_past_an_obstacle_corner_is_blocked():
    free = np.ones((2, 2), dtype=bool)
    free[0, 1] = False
    assert not segment_free(free, 0, 0, 1, 1)
    assert segment_free(free, 1, 0, 1, 1)


def test_a_blocked_cell_touched_only_at_its_corner_blocks():
    free = np.ones((2, 2), dtype=bool)
    free[0, 0] = False
    assert segment_free(free, 1, 0, 0, 1) is False  # touches (0,0) at the shared corner
    free = np.ones((3, 3), dtype=bool)
    free[0, 0] = False
    assert segment_free(free, 2, 0, 0, 2)  # the anti-diagonal passes corners of (0,1),(1,0)...
    assert not segment_free(free, 2, 2, 0, 0)


def test_corner_crossing_mid_segment_touches_both_side_cells():
    # (0,0)->(2,6) passes exactly through the corner (0.5, 1.5): cells (0,2) and (1,1).
    cells = {tuple(x) for x in supercover_cells(0, 0, 2, 6).tolist()}
    assert {(0, 1), (0, 2), (1, 1), (1, 2)} <= cells
    for blocked in [(0, 2), (1, 1)]:
        free = np.ones((3, 7), dtype=bool)
        free[blocked] = False
        assert not segment_free(free, 0, 0, 2, 6)


def test_out_of_bounds_endpoints_and_cells_are_blocked():
    free = np.ones((4, 4), dtype=bool)
    assert not segment_free(free, 0, 0, 0, 4)
    assert not segment_free(free, -1, 0, 2, 2)
    assert segment_free(free, 0, 0, 3, 3)


@given(grids(), st.integers(0, 2**31 - 1))
@settings(max_examples=100)
def test_batched_checks_equal_single_checks(free, seed):
    h, w = free.shape
    rng = np.random.default_rng(seed)
    segs = np.column_stack([
        rng.integers(0, h, 30), rng.integers(0, w, 30), rng.integers(0, h, 30),
        rng.integers(0, w, 30),
    ]).astype(np.int64)
    single = [segment_free(free, *s) for s in segs]
    assert segments_free(free, segs).tolist() == single
    points = segs[:, :2].copy()
    pairs = np.column_stack([np.arange(30), rng.integers(0, 30, 30)]).astype(np.int64)
    expect = [segment_free(free, *points[a], *points[b]) for a, b in pairs]
    assert pairs_free(free, points, pairs).tolist() == expect


def test_greedy_shortcut_jumps_to_the_farthest_visible_waypoint():
    free = np.ones((5, 9), dtype=bool)
    free[0:4, 4] = False  # a wall with a gap at the bottom row
    path = np.array([[0, 0], [1, 0], [2, 1], [3, 2], [4, 3], [4, 4], [4, 5], [3, 6],
                     [2, 7], [1, 8], [0, 8]], dtype=np.int64)
    out, checks = greedy_shortcut(free, path)
    assert tuple(out[0]) == (0, 0) and tuple(out[-1]) == (0, 8)
    assert len(out) < len(path)
    for a, b in zip(out[:-1], out[1:], strict=True):
        assert brute_segment_free(free, *a, *b)
    assert polyline_length(out) <= polyline_length(path)
    assert checks > 0


def test_greedy_shortcut_of_a_straight_path_is_its_endpoints():
    free = np.ones((3, 10), dtype=bool)
    path = np.array([[1, c] for c in range(10)], dtype=np.int64)
    out, checks = greedy_shortcut(free, path)
    assert out.tolist() == [[1, 0], [1, 9]]
    assert checks == 1


def test_dedupe_and_length():
    path = dedupe_consecutive([[0, 0], [0, 0], [3, 4], [3, 4]])
    assert path.tolist() == [[0, 0], [3, 4]]
    assert polyline_length(path) == 5.0
    assert polyline_length(np.empty((0, 2))) == 0.0
