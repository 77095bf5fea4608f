"""IAPF: open and obstructed legs, clean local-minimum / iteration / deadline failures."""

import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mira.grid.families import generate_map
from mira.grid.missions import generate_mission
from mira.grid.occupancy import OccupancyGrid
from mira.planners import base, iapf
from mira.planners.base import Budget, MissionResult
from mira.planners.iapf import IAPFParams, IAPFPlanner
from mira.validate.validator import validate_mission

REASONS = {"local_minimum", "iteration_limit"}


def plan(free: np.ndarray, poses, params: IAPFParams | None = None, seed: int = 0,
         deadline_s: float = 30.0) -> MissionResult:
    """Run IAPF on a hand-built grid."""
    grid = OccupancyGrid(free)
    return IAPFPlanner(params).plan_mission(grid, np.asarray(poses, dtype=np.int64),
                                            np.random.default_rng(seed), Budget(),
                                            time.perf_counter() + deadline_s)


def assert_legs_valid(grid: OccupancyGrid, poses: np.ndarray, res: MissionResult) -> None:
    """Every delivered leg validates; every raw path moves only along free segments."""
    for j, leg in enumerate(res.legs):
        if leg.success:
            assert validate_mission(grid, poses[j:j + 2], [leg.waypoints]).valid
        else:
            assert leg.failure_reason in REASONS
            assert len(leg.waypoints) == 0
    for raw in res.artifacts["raw_paths"]:
        assert validate_mission(grid, raw[[0, -1]], [raw]).valid


def u_trap() -> tuple[np.ndarray, list[tuple[int, int]]]:
    """A U whose cup holds the start and whose bottom wall hides the goal (opening away)."""
    free = np.ones((40, 50), dtype=bool)
    free[8:33, 30] = False  # bottom of the U, between start and goal
    free[8, 5:31] = False  # the arms run away from the goal
    free[32, 5:31] = False
    return free, [(20, 18), (20, 40)]


def test_open_map_goes_straight_to_the_goal():
    free = np.ones((30, 40), dtype=bool)
    poses = np.array([(15, 3), (15, 36), (4, 30)])
    res = plan(free, poses)
    assert res.status == "ok" and res.failure_reason is None
    assert [leg.waypoints.tolist() for leg in res.legs] == [[[15, 3], [15, 36]],
                                                           [[15, 36], [4, 30]]]
    assert all(leg.diagnostics["escapes"] == 0 for leg in res.legs)
    assert validate_mission(OccupancyGrid(free), poses, [leg.waypoints for leg in res.legs]).valid
    assert res.counters.search_expansions == sum(leg.diagnostics["steps"] for leg in res.legs)
    assert res.counters.collision_checks >= res.counters.search_expansions


def test_convex_obstacle_in_the_way_is_passed():
    free = np.ones((40, 50), dtype=bool)
    free[15:26, 22:29] = False
    poses = np.array([(20, 5), (20, 45)])
    res = plan(free, poses)
    assert res.success
    assert validate_mission(OccupancyGrid(free), poses, [res.legs[0].waypoints]).valid
    assert_legs_valid(OccupancyGrid(free), poses, res)


def test_u_trap_fails_cleanly_with_local_minimum():
    free, poses = u_trap()
    p = IAPFParams()
    res = plan(free, poses, p)
    leg = res.legs[0]
    assert res.status == "failed" and res.failure_reason == "local_minimum"
    assert leg.failure_reason == "local_minimum" and not leg.success
    assert leg.diagnostics["escapes"] <= p.max_escapes
    assert 0 < leg.diagnostics["steps"] < p.max_steps
    assert leg.search_expansions == leg.diagnostics["steps"]
    assert_legs_valid(OccupancyGrid(free), np.asarray(poses), res)


def test_later_legs_are_attempted_after_a_failed_leg():
    free, poses = u_trap()
    poses = np.array([*poses, (30, 44)])
    res = plan(free, poses)
    assert len(res.legs) == 2
    assert res.legs[0].failure_reason == "local_minimum" and res.legs[1].success
    assert res.status == "failed" and res.failure_reason == "local_minimum"
    assert res.legs_completed == 1


def test_tiny_step_budget_gives_iteration_limit():
    free = np.ones((30, 40), dtype=bool)
    res = plan(free, [(15, 3), (15, 36)], IAPFParams(max_steps=5))
    assert res.status == "failed" and res.failure_reason == "iteration_limit"
    assert res.legs[0].failure_reason == "iteration_limit"
    assert res.legs[0].diagnostics["steps"] == 5


def test_past_deadline_times_out():
    free = np.ones((30, 40), dtype=bool)
    res = plan(free, [(15, 3), (15, 36)], deadline_s=-1.0)
    assert res.status == "timeout" and res.failure_reason == "deadline"
    assert res.legs == []


def test_deadline_inside_a_leg_stops_it(monkeypatch):
    # Between legs (the shared leg loop) in time; inside the leg, before its first chunk: late.
    monkeypatch.setattr(base, "past", lambda deadline: False)
    monkeypatch.setattr(iapf, "past", lambda deadline: True)
    free = np.ones((30, 40), dtype=bool)
    res = plan(free, [(15, 3), (15, 36), (3, 3)])
    assert res.status == "timeout" and res.failure_reason == "deadline"
    assert len(res.legs) == 1 and res.legs[0].failure_reason == "deadline"


def test_zero_length_leg_is_the_single_pose():
    free = np.ones((10, 10), dtype=bool)
    res = plan(free, [(4, 4), (4, 4)])
    assert res.success and res.legs[0].waypoints.tolist() == [[4, 4]]


@pytest.mark.parametrize("family", ["cross-zone", "bottleneck"])
def test_rng_is_ignored(family):
    grid = generate_map(family, 0).grid
    poses = generate_mission(grid, "random", 4, 1).poses
    runs = [IAPFPlanner().plan_mission(grid, poses, np.random.default_rng(seed), Budget(),
                                       time.perf_counter() + 30) for seed in (0, 1, 99)]
    first = runs[0]
    for other in runs[1:]:
        assert other.status == first.status and other.failure_reason == first.failure_reason
        assert [leg.waypoints.tolist() for leg in other.legs] == \
            [leg.waypoints.tolist() for leg in first.legs]
        assert other.counters == first.counters
    assert_legs_valid(grid, poses, first)


@st.composite
def rect_maps(draw):
    """A 30x40 open grid with 1-3 rectangles and three free poses in one component."""
    free = np.ones((30, 40), dtype=bool)
    for _ in range(draw(st.integers(1, 3))):
        r = draw(st.integers(0, 25))
        c = draw(st.integers(0, 35))
        free[r:r + draw(st.integers(2, 12)), c:c + draw(st.integers(2, 12))] = False
    mask = OccupancyGrid(free).largest_component_mask()
    cells = np.argwhere(mask)
    idx = draw(st.lists(st.integers(0, len(cells) - 1), min_size=3, max_size=3))
    return OccupancyGrid(mask), cells[idx]


@settings(max_examples=30)
@given(rect_maps())
def test_delivered_paths_always_validate(case):
    grid, poses = case
    res = IAPFPlanner().plan_mission(grid, poses, np.random.default_rng(0), Budget(),
                                     time.perf_counter() + 30)
    assert len(res.legs) == 2
    assert res.status in ("ok", "failed")
    assert_legs_valid(grid, poses, res)
    if res.success:
        assert validate_mission(grid, poses, [leg.waypoints for leg in res.legs]).valid
