"""Tests for mira.grid.missions: eligibility, patterns, determinism, errors, pose parsing."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mira.errors import InputError, MissionError
from mira.grid import missions
from mira.grid.missions import (
    PATTERNS,
    Mission,
    check_poses,
    format_poses,
    generate_mission,
    parse_poses,
)
from mira.grid.occupancy import OccupancyGrid

# --------------------------------------------------------------------------------------------
# Grids
# --------------------------------------------------------------------------------------------


def open_grid(h: int = 40, w: int = 60, name: str = "open") -> OccupancyGrid:
    """An obstacle-free h x w grid."""
    return OccupancyGrid(np.ones((h, w), dtype=bool), name=name)


def walled_grid() -> OccupancyGrid:
    """40x60 with two walls and a sealed 9x9 room (its own component) in the bottom-left."""
    free = np.ones((40, 60), dtype=bool)
    free[0:26, 29:31] = False  # vertical wall from the top
    free[20:22, 0:16] = False  # horizontal wall from the left
    free[30, 0:11] = False  # the sealed room: rows 31..39, cols 0..9
    free[30:40, 10] = False
    return OccupancyGrid(free, name="walled")


def sealed_room_mask(grid: OccupancyGrid) -> np.ndarray:
    """Mask of the sealed room of `walled_grid`."""
    mask = np.zeros(grid.shape, dtype=bool)
    mask[31:40, 0:10] = True
    return mask


def pairwise(poses: np.ndarray) -> np.ndarray:
    """Pairwise Euclidean distances between poses."""
    p = poses.astype(np.float64)
    return np.hypot(p[:, None, 0] - p[None, :, 0], p[:, None, 1] - p[None, :, 1])


def assert_valid(grid: OccupancyGrid, mission: Mission, n_targets: int, *,
                 clearance: float = 1.5, min_sep: float = 6.0,
                 keep_out: np.ndarray | None = None) -> None:
    """Check every generic mission invariant."""
    p = mission.poses
    assert p.dtype == np.int64
    assert p.shape == (n_targets + 1, 2)
    assert mission.n_targets == n_targets
    r, c = p[:, 0], p[:, 1]
    assert ((r >= 0) & (r < grid.height) & (c >= 0) & (c < grid.width)).all()
    assert grid.free[r, c].all()
    assert (grid.clearance[r, c] >= clearance).all()
    assert grid.largest_component_mask()[r, c].all()
    if keep_out is not None:
        assert not keep_out[r, c].any()
    assert len({tuple(x) for x in p.tolist()}) == n_targets + 1
    d = pairwise(p)
    off = ~np.eye(len(p), dtype=bool)
    assert (d[off] >= min_sep).all()


# --------------------------------------------------------------------------------------------
# Generic properties, every pattern
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("pattern", PATTERNS)
def test_valid_on_open_and_walled(pattern: str) -> None:
    for grid in (open_grid(), walled_grid()):
        for seed in range(5):
            mission = generate_mission(grid, pattern, 6, seed, cluster_radius=12.0)
            assert mission.pattern == pattern and mission.seed == seed
            assert_valid(grid, mission, 6)


@pytest.mark.parametrize("pattern", PATTERNS)
def test_avoids_small_component(pattern: str) -> None:
    grid = walled_grid()
    room = sealed_room_mask(grid)
    assert (room & (grid.clearance >= 1.5)).any()  # eligible but for the component
    for seed in range(10):
        p = generate_mission(grid, pattern, 8, seed, cluster_radius=12.0).poses
        assert not room[p[:, 0], p[:, 1]].any()


@pytest.mark.parametrize("pattern", PATTERNS)
def test_keep_out_mask_and_cells(pattern: str) -> None:
    grid = open_grid()
    keep = np.zeros(grid.shape, dtype=bool)
    keep[:, 25:35] = True
    keep[10:14, :] = True
    for seed in range(5):
        m1 = generate_mission(grid, pattern, 5, seed, keep_out=keep, cluster_radius=12.0)
        assert_valid(grid, m1, 5, keep_out=keep)
        m2 = generate_mission(grid, pattern, 5, seed, keep_out=np.argwhere(keep),
                              cluster_radius=12.0)
        assert m1 == m2


@pytest.mark.parametrize("pattern", PATTERNS)
def test_clearance_and_separation_options(pattern: str) -> None:
    grid = walled_grid()
    m = generate_mission(grid, pattern, 4, 3, clearance=3.0, min_separation=9.0,
                         cluster_radius=14.0)
    assert_valid(grid, m, 4, clearance=3.0, min_sep=9.0)


@pytest.mark.parametrize("pattern", PATTERNS)
def test_deterministic_and_seed_sensitive(pattern: str) -> None:
    grid = walled_grid()
    a = generate_mission(grid, pattern, 6, 11, cluster_radius=12.0)
    twin = OccupancyGrid(np.array(grid.free), name="other-name")
    b = generate_mission(twin, pattern, 6, 11, cluster_radius=12.0)
    assert np.array_equal(a.poses, b.poses) and a == b and hash(a) == hash(b)
    others = [generate_mission(grid, pattern, 6, s, cluster_radius=12.0).poses
              for s in range(12, 16)]
    assert all(not np.array_equal(a.poses, o) for o in others)


def test_patterns_draw_independently() -> None:
    grid = open_grid()
    qs = {tuple(generate_mission(grid, p, 3, 5, cluster_radius=12.0).poses[0]) for p in PATTERNS}
    assert len(qs) > 1


def test_q0_hugs_the_border() -> None:
    grid = open_grid()  # eligible (C >= 1.5) = rows 1..38, cols 1..58
    for pattern in PATTERNS:
        for seed in range(10):
            r, c = generate_mission(grid, pattern, 2, seed, cluster_radius=12.0).poses[0]
            assert r in (1, 38) or c in (1, 58)


def test_q0_is_nearest_eligible_to_border_point() -> None:
    free = np.zeros((30, 30), dtype=bool)
    free[10:20, 10:20] = True  # eligible: rows 11..18, cols 11..18
    grid = OccupancyGrid(free, name="island")
    for seed in range(10):
        r, c = generate_mission(grid, "random", 1, seed, min_separation=1.0).poses[0]
        assert r in (11, 18) or c in (11, 18)


def test_mission_value_object() -> None:
    m = Mission(poses=[[1, 2], [3, 4]], pattern="random", seed=0)
    assert m.poses.dtype == np.int64 and m.n_targets == 1
    assert not m.poses.flags.writeable
    assert m != Mission(poses=[[1, 2], [3, 5]], pattern="random", seed=0)
    with pytest.raises(ValueError):
        Mission(poses=np.zeros((0, 2)), pattern="random", seed=0)


# --------------------------------------------------------------------------------------------
# Pattern-specific properties
# --------------------------------------------------------------------------------------------


def test_cross_zone_alternates_starting_opposite_q0() -> None:
    for grid in (open_grid(), walled_grid()):
        w = grid.width
        starts = set()
        for seed in range(20):
            p = generate_mission(grid, "cross-zone", 7, seed).poses
            q0_left = p[0, 1] < w / 2
            starts.add(bool(q0_left))
            for k in range(1, 8):
                right = (k % 2 == 1) == q0_left
                col = p[k, 1]
                assert col >= 2 * w / 3 if right else col < w / 3
        assert starts == {True, False}  # both branches exercised


def test_clustered_within_radius_of_centre() -> None:
    grid = walled_grid()
    for seed in range(10):
        poses, centres = missions._draw(grid, "clustered", 6, seed, cluster_radius=12.0)
        assert len(centres) == 1
        targets = poses[1:]
        assert (np.hypot(*(targets - np.array(centres[0])).T) <= 12.0).all()
        assert pairwise(targets).max() <= 24.0


def test_alternating_two_groups() -> None:
    grid = open_grid()
    radius = 8.0
    for seed in range(10):
        poses, (a, b) = missions._draw(grid, "alternating", 7, seed, cluster_radius=radius)
        assert np.hypot(a[0] - b[0], a[1] - b[1]) >= 2 * radius
        targets = poses[1:]
        group_a, group_b = targets[0::2], targets[1::2]
        assert (np.hypot(*(group_a - np.array(a)).T) <= radius).all()
        assert (np.hypot(*(group_b - np.array(b)).T) <= radius).all()
        assert pairwise(group_a).max() <= 2 * radius
        assert pairwise(group_b).max() <= 2 * radius
        mission = generate_mission(grid, "alternating", 7, seed, cluster_radius=radius)
        assert np.array_equal(mission.poses, poses)


def test_distributed_greedy_non_increasing() -> None:
    for grid in (open_grid(), walled_grid()):
        for seed in range(10):
            p = generate_mission(grid, "distributed", 9, seed).poses
            d = pairwise(p)
            gaps = [d[j, :j].min() for j in range(2, len(p))]
            assert all(x >= y - 1e-9 for x, y in zip(gaps, gaps[1:], strict=False))


def test_distributed_spreads_more_than_random() -> None:
    grid = open_grid()

    def spread(pattern: str) -> float:
        vals = []
        for seed in range(10):
            d = pairwise(generate_mission(grid, pattern, 6, seed).poses)
            vals.append(d[~np.eye(7, dtype=bool)].min())
        return float(np.mean(vals))

    assert spread("distributed") > spread("random")


# --------------------------------------------------------------------------------------------
# Errors
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("pattern", PATTERNS)
def test_too_many_targets_raises(pattern: str) -> None:
    grid = open_grid(12, 12, name="room12")
    with pytest.raises(MissionError) as err:
        generate_mission(grid, pattern, 20, 0)
    msg = str(err.value)
    assert f"'{pattern}'" in msg and "'room12'" in msg and "cannot place" in msg


def test_clustered_message_names_constraint() -> None:
    grid = open_grid(name="x")
    with pytest.raises(MissionError) as err:
        generate_mission(grid, "clustered", 8, 1, cluster_radius=5.0)
    msg = str(err.value)
    assert "of 8 for pattern 'clustered' on map 'x'" in msg
    assert "within 5.0 cells of the cluster centre" in msg
    assert "at least 6.0 cells" in msg and "tried 20 cluster centres" in msg


def test_alternating_centres_too_far_apart() -> None:
    with pytest.raises(MissionError, match="cluster centre B.*tried 20 centre pairs"):
        generate_mission(open_grid(30, 30), "alternating", 4, 0, cluster_radius=20.0)


def test_cross_zone_narrow_map() -> None:
    free = np.ones((30, 40), dtype=bool)
    free[:, :14] = False  # nothing usable in the left third
    with pytest.raises(MissionError, match="left third"):
        generate_mission(OccupancyGrid(free, name="narrow"), "cross-zone", 2, 0)


@pytest.mark.parametrize("pattern", PATTERNS)
def test_empty_eligible_set(pattern: str) -> None:
    stripes = np.ones((20, 30), dtype=bool)
    stripes[:, ::2] = False  # one-wide corridors: clearance 1 everywhere
    for free in (np.ones((2, 30), dtype=bool), stripes):
        with pytest.raises(MissionError, match="cannot place q0"):
            generate_mission(OccupancyGrid(free, name="thin"), pattern, 2, 0)
    keep_all = np.ones((40, 60), dtype=bool)
    with pytest.raises(MissionError, match="q0"):
        generate_mission(open_grid(), pattern, 2, 0, keep_out=keep_all)


def test_bad_arguments() -> None:
    grid = open_grid()
    with pytest.raises(MissionError) as err:
        generate_mission(grid, "zigzag", 3, 0)
    assert "'zigzag'" in str(err.value)
    assert all(p in str(err.value) for p in PATTERNS)
    for n in (0, -1, 2.5, True):
        with pytest.raises(MissionError, match="n_targets"):
            generate_mission(grid, "random", n, 0)  # type: ignore[arg-type]
    with pytest.raises(MissionError, match="seed"):
        generate_mission(grid, "random", 2, -1)
    with pytest.raises(MissionError, match="cluster_radius"):
        generate_mission(grid, "clustered", 2, 0, cluster_radius=0.0)
    with pytest.raises(MissionError, match="keep_out"):
        generate_mission(grid, "random", 2, 0, keep_out=np.array([[100, 0]]))
    with pytest.raises(MissionError, match="keep_out"):
        generate_mission(grid, "random", 2, 0, keep_out=np.zeros((3, 3), dtype=bool))


# --------------------------------------------------------------------------------------------
# Hypothesis: valid mission or MissionError, nothing else
# --------------------------------------------------------------------------------------------


@st.composite
def blocky_grids(draw: st.DrawFn) -> OccupancyGrid:
    """Random grids <= 48x64 made of obstacle blocks of a random size and density."""
    h = draw(st.integers(4, 48))
    w = draw(st.integers(4, 64))
    block = draw(st.integers(1, 6))
    density = draw(st.floats(0.0, 0.6))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    coarse = rng.random((-(-h // block), -(-w // block))) < density
    blocked = np.kron(coarse, np.ones((block, block), dtype=bool))[:h, :w]
    return OccupancyGrid(~blocked, name="hyp")


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(grid=blocky_grids(), pattern=st.sampled_from(PATTERNS), n=st.integers(2, 9),
       seed=st.integers(0, 2**31 - 1), radius=st.sampled_from([8.0, 20.0]))
def test_hypothesis_valid_or_mission_error(grid: OccupancyGrid, pattern: str, n: int,
                                           seed: int, radius: float) -> None:
    try:
        mission = generate_mission(grid, pattern, n, seed, cluster_radius=radius)
    except MissionError as exc:
        assert "cannot place" in str(exc)
        return
    assert_valid(grid, mission, n)


# --------------------------------------------------------------------------------------------
# parse_poses / format_poses / check_poses
# --------------------------------------------------------------------------------------------


@given(st.lists(st.tuples(st.integers(-10**9, 10**9), st.integers(-10**9, 10**9)),
                min_size=1, max_size=12))
def test_parse_format_round_trip(cells: list[tuple[int, int]]) -> None:
    arr = np.array(cells, dtype=np.int64)
    text = format_poses(arr)
    back = parse_poses(text)
    assert back.dtype == np.int64 and back.shape == (len(cells), 2)
    assert np.array_equal(back, arr)
    assert format_poses(parse_poses(text + ";")) == text


def test_parse_whitespace_and_trailing_semicolon() -> None:
    got = parse_poses(" 1 , 2 ;\t3,4 ; -5,+6 ;\n")
    assert got.tolist() == [[1, 2], [3, 4], [-5, 6]]
    assert parse_poses("7,8").tolist() == [[7, 8]]


@pytest.mark.parametrize(("text", "item"), [
    ("1,2;3,4;x,5", 3),
    ("1,2;3", 2),
    ("1,2;;3,4", 2),
    ("1.5,2", 1),
    ("1,2,3", 1),
    ("1,2;3,4;;", 3),
    ("a", 1),
    ("1,", 1),
])
def test_parse_malformed(text: str, item: int) -> None:
    with pytest.raises(InputError) as err:
        parse_poses(text, source="--targets")
    msg = str(err.value)
    assert msg.startswith("--targets: item ") and f"item {item} " in msg
    assert "is not 'row,col' with integer row and col" in msg


def test_parse_message_example() -> None:
    with pytest.raises(InputError, match=r"^--poses: item 3 'x,5' is not 'row,col' with integer"):
        parse_poses("1,2;3,4;x,5")


@pytest.mark.parametrize("text", ["", "   ", ";", " ; "])
def test_parse_empty(text: str) -> None:
    with pytest.raises(InputError, match="--poses: empty pose list"):
        parse_poses(text)


def test_check_poses_ok() -> None:
    grid = walled_grid()
    check_poses(grid, parse_poses("1,1;39,59;5,40"))
    check_poses(grid, generate_mission(grid, "distributed", 5, 0).poses)


def test_check_poses_errors() -> None:
    grid = walled_grid()
    cases = [
        ("1,1;2,2;40,3", r"pose 2 at \(40,3\) is outside the 40x60 grid"),
        ("-1,3;2,2", r"pose 0 \(q0\) at \(-1,3\) is outside the 40x60 grid"),
        ("1,1;5,29", r"pose 1 at \(5,29\) is in an obstacle"),
        ("1,1;2,2;35,5", r"pose 2 at \(35,5\) is not reachable from pose 1 at \(2,2\)"),
    ]
    for text, pattern in cases:
        with pytest.raises(InputError, match=r"^--poses: " + pattern):
            check_poses(grid, parse_poses(text))
    with pytest.raises(InputError, match="at least 2 poses"):
        check_poses(grid, parse_poses("1,1"), source="mission.yaml")
    with pytest.raises(InputError, match="^mission.yaml: "):
        check_poses(grid, parse_poses("1,1"), source="mission.yaml")
    with pytest.raises(InputError, match="integer cells"):
        check_poses(grid, np.array([[1.5, 2.0], [3.0, 4.0]]))
