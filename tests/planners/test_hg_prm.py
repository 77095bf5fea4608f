"""HG-PRM and LE-HG-PRM: validated legs, determinism, ceiling exemption, deadline, retries."""

import time

import numpy as np
import pytest

from mira.grid.families import generate_map
from mira.grid.missions import generate_mission
from mira.grid.occupancy import OccupancyGrid
from mira.planners.base import Budget
from mira.planners.graph.roadmap import graph_astar
from mira.planners.hg_graph import HGPRMParams, LegContext, layered_sample, weighted_graph_astar
from mira.planners.hg_prm import HGPRMPlanner
from mira.planners.le_hg_prm import LE_HG_PRM_PROFILES, LEHGPRMParams, LEHGPRMPlanner
from mira.validate.validator import validate_mission

PLANNERS = [HGPRMPlanner, LEHGPRMPlanner]


def plan(planner, grid, poses, seed=0, ceiling=None, deadline_s=60.0):
    return planner.plan_mission(grid, np.asarray(poses), np.random.default_rng(seed),
                                Budget(node_ceiling=ceiling), time.perf_counter() + deadline_s)


def assert_valid(grid, poses, result):
    assert result.status == "ok", (result.status, result.failure_reason)
    report = validate_mission(grid, poses, [leg.waypoints for leg in result.legs])
    assert report.valid, report


@pytest.fixture(scope="module")
def open_grid():
    return OccupancyGrid(np.ones((30, 40), dtype=bool))


@pytest.fixture(scope="module")
def rooms():
    grid = generate_map("rooms", 0).grid
    return grid, generate_mission(grid, "random", 6, 0).poses


@pytest.mark.parametrize("cls", PLANNERS)
def test_open_map_solved_and_validated(cls, open_grid):
    poses = np.array([[2, 2], [27, 37], [5, 30], [5, 30], [20, 4]])
    res = plan(cls(), open_grid, poses)
    assert_valid(open_grid, poses, res)
    assert len(res.legs[2].waypoints) == 1  # s == t gives [s]
    assert res.legs[0].length == pytest.approx(np.hypot(25, 35))


@pytest.mark.parametrize("cls", PLANNERS)
def test_rooms_mission_validated_and_counted(cls, rooms):
    grid, poses = rooms
    res = plan(cls(), grid, poses, seed=3)
    assert_valid(grid, poses, res)
    c = res.counters
    assert c.collision_checks == sum(leg.collision_checks for leg in res.legs) > 0
    assert c.search_expansions == sum(leg.search_expansions for leg in res.legs) > 0
    assert c.nodes_initial + c.nodes_added == sum(leg.diagnostics["nodes"] for leg in res.legs)
    assert c.nodes_added == sum(leg.nodes_added for leg in res.legs)
    assert all(leg.diagnostics["nodes"] <= c.nodes_resident_max for leg in res.legs)
    assert res.diagnostics["ceiling_exempt"] is True


@pytest.mark.parametrize("cls", PLANNERS)
def test_deterministic_under_a_fixed_seed(cls, rooms):
    grid, poses = rooms
    a, b = plan(cls(), grid, poses, seed=11), plan(cls(), grid, poses, seed=11)
    assert [leg.waypoints.tolist() for leg in a.legs] == [leg.waypoints.tolist() for leg in b.legs]
    assert a.counters == b.counters


@pytest.mark.parametrize("cls", PLANNERS)
def test_node_ceiling_is_ignored_and_true_peak_recorded(cls, rooms):
    grid, poses = rooms
    free = plan(cls(), grid, poses, seed=5)
    capped = plan(cls(), grid, poses, seed=5, ceiling=10)
    assert_valid(grid, poses, capped)
    assert capped.counters == free.counters
    peak = max(leg.diagnostics["nodes"] for leg in capped.legs)
    assert capped.counters.nodes_resident_max == peak >= 120
    assert capped.diagnostics["ignored_node_ceiling"] == 10


@pytest.mark.parametrize("cls", PLANNERS)
def test_past_deadline_times_out(cls, open_grid):
    res = plan(cls(), open_grid, [[2, 2], [20, 30], [5, 5]], deadline_s=-1.0)
    assert (res.status, res.failure_reason) == ("timeout", "deadline")
    assert not res.success


def split_grid():
    free = np.ones((30, 40), dtype=bool)
    free[:, 19:21] = False
    return OccupancyGrid(free)


@pytest.mark.parametrize("cls", PLANNERS)
def test_disconnected_pair_fails_no_path_after_all_retries(cls):
    grid = split_grid()
    res = plan(cls(), grid, [[5, 5], [10, 8], [10, 30], [12, 10]])
    assert (res.status, res.failure_reason) == ("failed", "no_path")
    ok, bad, bad2 = res.legs
    assert ok.success and not bad.success and not bad2.success
    assert bad.failure_reason == "no_path"
    assert bad.diagnostics["retries"] == 3
    assert bad.diagnostics["nodes"] == bad.diagnostics["nodes_initial"] + 3 * 100
    assert bad.collision_checks > 0


def test_retry_rounds_add_nodes_on_a_maze():
    grid = generate_map("maze", 0).grid
    poses = generate_mission(grid, "distributed", 4, 0).poses
    planner = HGPRMPlanner(params=HGPRMParams(n_hg=5))
    res = plan(planner, grid, poses, seed=2)
    retried = [leg for leg in res.legs if leg.diagnostics.get("retries", 0) > 0]
    assert retried
    for leg in retried:
        d = leg.diagnostics
        assert d["nodes"] == d["nodes_initial"] + 100 * d["retries"]
    assert res.counters.refine_rounds == sum(leg.diagnostics["retries"] for leg in res.legs)
    assert res.counters.nodes_added >= 100
    for j, leg in enumerate(res.legs):
        if leg.success:
            assert validate_mission(grid, poses[j:j + 2], [leg.waypoints]).valid


def test_heuristic_layer_concentrates_samples_in_the_corridor():
    grid = generate_map("rooms", 1).grid
    cells = np.argwhere(grid.free)
    s, t = tuple(cells[0]), tuple(cells[len(cells) // 2])
    ctx = LegContext.build(grid, s, t, 2.0)
    picked, layer = layered_sample(ctx, 300, 4.0, (0.5, 0.2, 0.3), np.random.default_rng(0))
    assert np.bincount(layer, minlength=4)[1:].tolist() == [150, 60, 90]
    assert len(np.unique(picked, axis=0)) == 300
    assert not any((tuple(c) in (s, t)) for c in picked.tolist())
    e = ctx.e[ctx.free_index(picked)]
    assert e[layer == 1].mean() < 0.5 * e[layer == 3].mean()
    assert np.all(grid.clearance[tuple(picked[layer == 2].T)] <= 2.0)


def test_weighted_astar_finds_the_plain_astar_path_without_weight():
    rng = np.random.default_rng(0)
    pts = rng.integers(0, 50, size=(60, 2)).astype(np.float64)
    edges = np.array([(i, j) for i in range(60) for j in range(i + 1, 60)
                      if np.hypot(*(pts[i] - pts[j])) < 12])
    a = np.concatenate([edges[:, 0], edges[:, 1]])
    b = np.concatenate([edges[:, 1], edges[:, 0]])
    order = np.argsort(a, kind="stable")
    a, b = a[order], b[order]
    w = np.hypot(*(pts[a] - pts[b]).T)
    indptr = np.zeros(61, dtype=np.int64)
    np.cumsum(np.bincount(a, minlength=60), out=indptr[1:])
    ref = graph_astar(indptr, b, w, pts, 0, 1)
    plain = weighted_graph_astar(indptr, b, w, pts, 0, 1, 0.0)
    assert plain[1] == pytest.approx(ref[1])
    weighted = weighted_graph_astar(indptr, b, w, pts, 0, 1, 0.5)
    if np.isfinite(ref[1]):
        assert ref[1] <= weighted[1] <= 1.5 * ref[1] + 1e-9


def test_le_profiles_and_structure_diagnostics(open_grid, rooms):
    assert LE_HG_PRM_PROFILES["default"].n_le == 300
    assert LE_HG_PRM_PROFILES["frozen"].n_le == 120
    frozen = LEHGPRMPlanner.for_profile("frozen")
    assert (frozen.name, frozen.profile, frozen.params.n_struct) == ("le-hg-prm", "frozen", 60)
    grid, poses = rooms
    res = plan(frozen, grid, poses, seed=1)
    assert_valid(grid, poses, res)
    for leg in res.legs:
        d = leg.diagnostics
        assert d["n_struct"] <= max(60, d["struct_doors"])
        assert d["struct_doors"] >= d["n_doors"] - 2  # all doors, bar any at s or t
        if d["retries"] == 0:
            assert d["nodes"] == 120
    hg = HGPRMPlanner()
    assert (hg.name, hg.profile, hg.params.n_hg, hg.params.beta) == ("hg-prm", "default", 300, 4.0)
    assert hg.params.layers == (0.5, 0.2, 0.3) and hg.params.r_hg == 3
    assert LEHGPRMParams().structure.w_door == 2.5 and LEHGPRMParams().structure.s_sk == 6.0
    assert "2D adaptation" in (HGPRMPlanner.__doc__ or "")
    assert "2D adaptation" in (LEHGPRMPlanner.__doc__ or "")
