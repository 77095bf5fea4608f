"""The independent validator against a brute-force reference and on hand-made paths."""

import numpy as np
import pytest
from _brute import brute_cells, brute_segment_free
from hypothesis import given, settings
from hypothesis import strategies as st

from mira.grid.occupancy import OccupancyGrid
from mira.planners.geometry.collision import supercover_cells
from mira.validate.validator import segment_cells, segments_cells, validate_mission

coord = st.integers(-4, 15)


@given(coord, coord, coord, coord)
@settings(max_examples=500)
def test_segment_cells_equal_brute_force(r0, c0, r1, c1):
    cells = segment_cells(r0, c0, r1, c1)
    got = {tuple(x) for x in cells.tolist()}
    assert got == brute_cells(r0, c0, r1, c1)
    assert len(got) == len(cells)


@given(st.lists(st.tuples(coord, coord, coord, coord), min_size=1, max_size=6),
       st.tuples(st.integers(-2, 6), st.integers(0, 12), st.integers(-2, 6), st.integers(0, 12)))
@settings(max_examples=300)
def test_batched_segments_equal_one_at_a_time(segments, box_parts):
    rlo, rspan, clo, cspan = box_parts
    box = (rlo, rlo + rspan, clo, clo + cspan)
    cells, owner = segments_cells(np.array(segments), box)
    for i, seg in enumerate(segments):
        got = sorted(map(tuple, cells[owner == i].tolist()))
        assert got == sorted(map(tuple, segment_cells(*seg, box).tolist())), (seg, box)
        assert got == sorted(c for c in brute_cells(*seg) if box[0] <= c[0] <= box[1]
                             and box[2] <= c[1] <= box[3])


@given(coord, coord, coord, coord)
@settings(max_examples=300)
def test_validator_and_planner_traversals_agree(r0, c0, r1, c1):
    a = {tuple(x) for x in segment_cells(r0, c0, r1, c1).tolist()}
    b = {tuple(x) for x in supercover_cells(r0, c0, r1, c1).tolist()}
    assert a == b


def _grid(rows):
    return OccupancyGrid(np.array([[ch == "." for ch in row] for row in rows]))


def test_exact_corner_contact_is_a_collision():
    grid = _grid(["..", "#."])
    poses = np.array([[0, 0], [1, 1]])
    rep = validate_mission(grid, poses, [[[0, 0], [1, 1]]])
    assert not rep.valid
    assert rep.collision_cells == 1 and rep.invalid_segments == 1
    assert rep.min_clearance == 0.0
    ok = validate_mission(grid, poses, [[[0, 0], [0, 1], [1, 1]]])
    assert ok.valid and ok.collision_cells == 0 and ok.invalid_segments == 0
    assert ok.path_length == 2.0


def test_goal_mismatches_count_wrong_ends_missing_and_extra_legs():
    grid = OccupancyGrid(np.ones((5, 5), dtype=bool))
    poses = np.array([[0, 0], [0, 4], [4, 4]])
    good = [[[0, 0], [0, 4]], [[0, 4], [4, 4]]]
    assert validate_mission(grid, poses, good).valid
    wrong_end = [[[0, 0], [0, 3]], [[0, 3], [4, 4]]]
    assert validate_mission(grid, poses, wrong_end).goal_mismatches == 2
    swapped = [good[1], good[0]]
    assert validate_mission(grid, poses, swapped).goal_mismatches == 2
    missing = validate_mission(grid, poses, good[:1])
    assert missing.goal_mismatches == 1 and not missing.valid
    extra = validate_mission(grid, poses, [*good, [[4, 4], [0, 0]]])
    assert extra.goal_mismatches == 1
    empty_leg = validate_mission(grid, poses, [good[0], []])
    assert empty_leg.goal_mismatches == 1


def test_out_of_bounds_waypoints_are_counted_not_raised():
    grid = OccupancyGrid(np.ones((3, 3), dtype=bool))
    poses = np.array([[0, 0], [2, 2]])
    rep = validate_mission(grid, poses, [[[0, 0], [-2, 1], [2, 2]]])
    assert not rep.valid
    assert rep.out_of_bounds_cells > 0
    assert rep.invalid_segments == 2


def test_min_clearance_is_the_smallest_edt_on_the_touched_cells():
    free = np.ones((9, 9), dtype=bool)
    free[0, :] = False
    grid = OccupancyGrid(free)
    poses = np.array([[4, 4], [4, 6]])
    rep = validate_mission(grid, poses, [[[4, 4], [4, 6]]])
    assert rep.valid
    assert rep.min_clearance == float(grid.clearance[4, 4:7].min())
    assert rep.min_clearance == 3.0  # column 6 is 3 cells from the outside at column 9


def test_single_waypoint_leg_for_repeated_pose():
    grid = OccupancyGrid(np.ones((3, 3), dtype=bool))
    poses = np.array([[1, 1], [1, 1]])
    assert validate_mission(grid, poses, [[[1, 1]]]).valid


@st.composite
def grid_and_path(draw):
    h, w = draw(st.integers(2, 10)), draw(st.integers(2, 10))
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    free = rng.random((h, w)) >= draw(st.floats(0, 0.4))
    k = draw(st.integers(2, 6))
    pts = np.column_stack([rng.integers(-1, h + 1, k), rng.integers(-1, w + 1, k)])
    return free, pts


@given(grid_and_path())
@settings(max_examples=200)
def test_validator_counts_match_brute_force(case):
    free, pts = case
    grid = OccupancyGrid(free)
    poses = np.array([pts[0], pts[-1]])
    rep = validate_mission(grid, poses, [pts])
    h, w = free.shape
    touched = set()
    bad_segments = 0
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        cells = brute_cells(*a, *b)
        touched |= cells
        bad_segments += not brute_segment_free(free, *a, *b)
    oob = {c for c in touched if not (0 <= c[0] < h and 0 <= c[1] < w)}
    coll = {c for c in touched - oob if not free[c]}
    assert rep.out_of_bounds_cells == len(oob)
    assert rep.collision_cells == len(coll)
    assert rep.invalid_segments == bad_segments
    assert rep.valid == (not oob and not coll)


@given(st.integers(2, 8), st.integers(2, 8), st.lists(st.tuples(st.integers(-40, 48),
                                                                   st.integers(-40, 48)),
                                                         min_size=2, max_size=4))
@settings(max_examples=150)
def test_far_off_grid_segments_are_counted_within_the_ring(h, w, pts):
    """Off-grid cells are counted in the one-cell ring around the grid, exactly."""
    grid = OccupancyGrid(np.ones((h, w), dtype=bool))
    pts = np.asarray(pts)
    rep = validate_mission(grid, np.array([pts[0], pts[-1]]), [pts])
    ring = set()
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        ring |= {c for c in brute_cells(*a, *b) if -1 <= c[0] <= h and -1 <= c[1] <= w}
    oob = {c for c in ring if not (0 <= c[0] < h and 0 <= c[1] < w)}
    assert rep.out_of_bounds_cells == len(oob)
    inside = all(0 <= r < h and 0 <= c < w for r, c in pts)
    assert rep.valid == inside


@pytest.mark.parametrize("far", [[100_000_000, 5], [2**31 - 1, 5], [-(2**31 - 1), 2**31 - 1]])
def test_huge_waypoints_are_invalid_in_bounded_memory(far):
    """The attack reproduction: a waypoint 10^8 cells away used to allocate gigabytes."""
    import tracemalloc

    grid = OccupancyGrid(np.ones((20, 30), dtype=bool))
    poses = np.array([[2, 2], [5, 5]])
    tracemalloc.start()
    rep = validate_mission(grid, poses, [[[2, 2], far, [5, 5]]])
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert not rep.valid and rep.invalid_segments == 2 and rep.out_of_bounds_cells > 0
    assert peak < 5_000_000  # bytes: bounded by the 20x30 grid, not by 10^8


@pytest.mark.parametrize("bad", [[2**40, 5], [1e23, 5], [float("nan"), 5], [float("inf"), 1],
                                 [2.5, 3], ["a", 3], [True, 3]])
def test_non_integer_or_huge_waypoints_are_an_invalid_path_not_an_error(bad):
    grid = OccupancyGrid(np.ones((20, 30), dtype=bool))
    rep = validate_mission(grid, np.array([[2, 2], [5, 5]]), [[[2, 2], bad, [5, 5]]])
    assert not rep.valid and rep.invalid_segments >= 1


@pytest.mark.parametrize("coord", ["100000000000000000000000", "1e23", "1099511627776"])
def test_verify_rejects_huge_coordinates_with_one_line(tmp_path, capsys, coord):
    from _cli import run

    grid_path = tmp_path / "g.npy"
    np.save(grid_path, np.ones((20, 30), dtype=bool))
    paths = tmp_path / "p.json"
    leg = f"[[2, 2], [{coord}, 5], [5, 5]]"
    paths.write_text(f'{{"poses": [[2, 2], [5, 5]], "legs": [{leg}]}}')
    code, out, err = run(["verify", grid_path, paths], capsys)
    assert code == 2 and "p.json" in err and "legs[0]" in err
    assert len(err.strip().splitlines()) == 1


def test_verify_of_a_far_but_int32_waypoint_is_an_invalid_path(tmp_path, capsys):
    from _cli import run

    grid_path = tmp_path / "g.npy"
    np.save(grid_path, np.ones((20, 30), dtype=bool))
    paths = tmp_path / "p.json"
    paths.write_text('{"poses": [[2, 2], [5, 5]], "legs": [[[2, 2], [100000000, 5], [5, 5]]]}')
    code, out, _ = run(["verify", grid_path, paths, "--json"], capsys)
    assert code == 1 and '"valid": false' in out
