"""MIRA-PRM's `anytime` profile: an unsolved leg fails only out of nodes, out of time or when
no grid path exists; the ceiling still binds; the default profile keeps the paper's rounds."""

import time

import numpy as np
import pytest

from mira.evaluate.mission import evaluate_mission
from mira.grid.families import generate_map
from mira.grid.missions import generate_mission
from mira.grid.occupancy import OccupancyGrid
from mira.planners.base import (
    REASON_CEILING_EXHAUSTED,
    REASON_DEADLINE,
    REASON_NO_PATH,
    REASON_UNREACHABLE,
    Budget,
)
from mira.planners.mira_prm.placement import guide_chain
from mira.planners.prm import prm_star_k
from mira.planners.registry import REGISTRY
from mira.validate.validator import segment_cells

ANYTIME_REASONS = {REASON_CEILING_EXHAUSTED, REASON_DEADLINE, REASON_UNREACHABLE}


def _plan(profile, grid, poses, seed, ceiling, deadline_s=30.0):
    planner = REGISTRY["mira-prm"].factory(profile)
    return planner.plan_mission(grid, poses, np.random.default_rng(seed), Budget(ceiling),
                                time.perf_counter() + deadline_s)


@pytest.fixture(scope="module")
def maze_case():
    """A maze mission where the paper's rounds give up with 9 of 120 nodes unused."""
    grid = generate_map("maze", 1).grid
    return grid, generate_mission(grid, "distributed", 6, 0).poses


@pytest.mark.parametrize("profile", ["default", "anytime"])
def test_paper_gives_up_with_budget_left_and_default_and_anytime_solve(maze_case, profile):
    grid, poses = maze_case
    paper = _plan("paper", grid, poses, 10, 120)
    assert not paper.success and paper.failure_reason == REASON_NO_PATH
    assert paper.counters.nodes_resident_max < 120
    anytime = _plan(profile, grid, poses, 10, 120)
    assert anytime.success
    assert anytime.counters.nodes_resident_max <= 120
    rounds = [leg.diagnostics["anytime_nodes"] for leg in anytime.legs]
    assert any(rounds)  # at least one leg needed rounds beyond the paper's
    for leg in anytime.legs:
        per_round = [int(n) for n in leg.diagnostics["anytime_nodes"].split(",") if n]
        assert leg.diagnostics["anytime_rounds"] == len(per_round)
        assert sum(per_round) <= leg.nodes_added
    ev = evaluate_mission(grid, poses, "mira-prm", np.random.default_rng(10), node_ceiling=120,
                          profile=profile)
    assert ev.validated


def test_anytime_is_deterministic(maze_case):
    grid, poses = maze_case
    a, b = (_plan("anytime", grid, poses, 10, 120) for _ in range(2))
    assert [leg.waypoints.tolist() for leg in a.legs] == [leg.waypoints.tolist()
                                                          for leg in b.legs]
    assert a.counters == b.counters


@pytest.mark.parametrize("ceiling", [24, 40, 80])
def test_a_failed_leg_says_why_and_the_ceiling_binds(maze_case, ceiling):
    grid, poses = maze_case
    res = _plan("anytime", grid, poses, 3, ceiling)
    assert res.counters.nodes_resident_max <= ceiling
    failed = [leg for leg in res.legs if not leg.success]
    assert {leg.failure_reason for leg in failed} <= ANYTIME_REASONS
    if any(leg.failure_reason == REASON_CEILING_EXHAUSTED for leg in failed):
        assert res.counters.nodes_resident_max == ceiling


def test_small_ceiling_is_exhausted_not_given_up(maze_case):
    grid, poses = maze_case
    res = _plan("anytime", grid, poses, 3, 16)
    assert not res.success
    assert res.failure_reason == REASON_CEILING_EXHAUSTED
    assert res.counters.nodes_resident_max == 16


def test_passed_deadline_is_a_timeout(maze_case):
    grid, poses = maze_case
    res = _plan("anytime", grid, poses, 3, 120, deadline_s=-1.0)
    assert res.status == "timeout" and res.failure_reason == REASON_DEADLINE


def test_disconnected_poses_are_unreachable_without_spending_nodes():
    free = np.ones((30, 40), dtype=bool)
    free[:, 20] = False  # two halves, no door
    grid = OccupancyGrid(free)
    poses = np.array([[5, 5], [25, 35], [5, 10]], dtype=np.int64)
    res = _plan("anytime", grid, poses, 0, 100)
    first = res.legs[0]
    assert not first.success and first.failure_reason == REASON_UNREACHABLE
    assert first.diagnostics["anytime_rounds"] == 0


def test_anytime_connects_with_at_least_prm_star_k():
    planner = REGISTRY["mira-prm"].factory("anytime")
    assert planner.cfg.anytime and planner.cfg.connect_star
    paper = REGISTRY["mira-prm"].factory("paper")
    assert not paper.cfg.anytime and not paper.cfg.connect_star and not paper.cfg.multires
    default = REGISTRY["mira-prm"].factory("default")
    assert default.cfg.anytime and default.cfg.multires and not default.cfg.connect_star
    grid = OccupancyGrid(np.ones((40, 40), dtype=bool))
    poses = np.array([[2, 2], [37, 37]], dtype=np.int64)
    res = planner.plan_mission(grid, poses, np.random.default_rng(0), Budget(100),
                               time.perf_counter() + 10)
    n0 = res.counters.nodes_initial
    # every node has at least k*(n0) neighbours in the open grid (all pairs are free)
    assert res.counters.edges >= n0 * prm_star_k(n0) / 2


def test_guide_chain_links_are_free_where_the_guide_is():
    free = np.ones((20, 30), dtype=bool)
    free[5:15, 10] = False
    grid = OccupancyGrid(free)
    poly = np.array([[10, 2], [2, 10], [10, 27]], dtype=np.int64)
    chain = guide_chain(grid.free, poly, 8)
    assert chain[0].tolist() == [10, 2] and chain[-1].tolist() == [10, 27]
    assert grid.free[chain[:, 0], chain[:, 1]].all()
    for a, b in zip(chain[:-1], chain[1:], strict=True):
        cells = segment_cells(*a, *b)
        assert grid.free[cells[:, 0], cells[:, 1]].all()
    assert len(chain) <= 4  # long visible stretches become one link
