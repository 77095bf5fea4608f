"""Grid A*: optimal 8-connected lengths without corner cutting, against plain Dijkstra."""

import math

import numpy as np
from _brute import dijkstra_length
from hypothesis import given, settings
from hypothesis import strategies as st

from mira.planners.geometry.astar_grid import astar, grid_path_length


@st.composite
def grid_and_pair(draw):
    h, w = draw(st.integers(1, 14)), draw(st.integers(1, 14))
    rng = np.random.default_rng(draw(st.integers(0, 2**31 - 1)))
    free = rng.random((h, w)) >= draw(st.floats(0, 0.45))
    s = (draw(st.integers(0, h - 1)), draw(st.integers(0, w - 1)))
    t = (draw(st.integers(0, h - 1)), draw(st.integers(0, w - 1)))
    return free, s, t


@given(grid_and_pair())
@settings(max_examples=300)
def test_astar_length_is_optimal(case):
    free, s, t = case
    res = astar(free, s, t)
    expected = dijkstra_length(free, s, t)
    if math.isinf(expected):
        assert not res.found and math.isinf(res.length)
        return
    assert res.found
    assert math.isclose(res.length, expected, rel_tol=1e-12, abs_tol=1e-12)
    cells = res.cells
    assert tuple(cells[0]) == s and tuple(cells[-1]) == t
    assert free[cells[:, 0], cells[:, 1]].all()
    steps = np.diff(cells, axis=0)
    assert (np.abs(steps).max(axis=1) == 1).all() if len(steps) else True
    for (r, c), (dr, dc) in zip(cells[:-1], steps, strict=False):
        if dr and dc:
            assert free[r + dr, c] and free[r, c + dc], "no corner cutting"
    assert math.isclose(grid_path_length(cells), res.length)


def test_no_corner_cutting_forces_the_long_way():
    free = np.array([[1, 0], [0, 1]], dtype=bool)
    assert not astar(free, (0, 0), (1, 1)).found


def test_start_equals_goal():
    res = astar(np.ones((3, 3), dtype=bool), (1, 1), (1, 1))
    assert res.found and res.length == 0.0 and res.cells.tolist() == [[1, 1]]


def test_blocked_or_out_of_bounds_endpoints_have_no_path():
    free = np.ones((3, 3), dtype=bool)
    free[2, 2] = False
    assert not astar(free, (0, 0), (2, 2)).found
    assert not astar(free, (0, 0), (5, 5)).found


def test_open_grid_octile_length_and_determinism():
    free = np.ones((30, 40), dtype=bool)
    a = astar(free, (2, 3), (25, 37))
    b = astar(free, (2, 3), (25, 37))
    assert np.array_equal(a.cells, b.cells)
    dx, dy = 34, 23
    assert math.isclose(a.length, (dx - dy) + math.sqrt(2) * dy)
