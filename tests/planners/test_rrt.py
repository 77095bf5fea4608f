"""RRT, RRT* and MMD-RRT: solved and validated missions, determinism, limits, deadlines."""

import math
import time

import numpy as np
import pytest

from mira.grid.families import generate_map
from mira.grid.missions import generate_mission
from mira.grid.occupancy import OccupancyGrid
from mira.planners.base import Budget, TimeBreakdown
from mira.planners.geometry.collision import segment_free
from mira.planners.graph.trees import N_NODES, Tree, rrt_chunk, rrt_star_chunk
from mira.planners.rrt import (
    MMDRRTParams,
    MMDRRTPlanner,
    RRTParams,
    RRTPlanner,
    RRTStarParams,
    RRTStarPlanner,
    density_step_map,
    free_cells,
    goal_biased_samples,
)
from mira.validate.validator import validate_mission

PLANNERS = {
    "rrt": (RRTPlanner, RRTParams, "max_iter"),
    "rrt-star": (RRTStarPlanner, RRTStarParams, "n_iter"),
    "mmd-rrt": (MMDRRTPlanner, MMDRRTParams, "max_iter"),
}


def make(name: str, **params):
    """A planner by name with profile overrides."""
    cls, params_cls, _ = PLANNERS[name]
    return cls(params_cls(**params)) if params else cls()


def run(planner, grid, poses, seed=0, deadline_s=60.0):
    """plan_mission with a fresh seeded generator and a relative deadline."""
    return planner.plan_mission(grid, np.asarray(poses), np.random.default_rng(seed), Budget(),
                                time.perf_counter() + deadline_s)


def waypoints(res):
    """Delivered legs as lists (comparable across runs)."""
    return [leg.waypoints.tolist() for leg in res.legs]


@pytest.fixture(scope="module")
def open_map():
    grid = OccupancyGrid(np.ones((40, 56), dtype=bool), name="open")
    poses = np.array([[2, 2], [37, 53], [5, 50], [30, 4], [20, 28]])
    return grid, poses


@pytest.fixture(scope="module")
def rooms():
    grid = generate_map("rooms", 0).grid
    return grid, generate_mission(grid, "random", 6, 0).poses


@pytest.fixture(scope="module")
def split():
    free = np.ones((30, 40), dtype=bool)
    free[:, 19:21] = False
    return OccupancyGrid(free, name="split")


@pytest.mark.parametrize("name", list(PLANNERS))
def test_identity_and_profile(name):
    planner = make(name)
    _, params_cls, _ = PLANNERS[name]
    assert planner.name == name and planner.profile == "default"
    assert planner.params == params_cls()
    assert planner.__doc__


def test_profile_defaults_follow_the_spec():
    assert (RRTParams().eta, RRTParams().p_goal, RRTParams().max_iter) == (6.0, 0.10, 5000)
    p = RRTStarParams()
    assert (p.eta, p.p_goal, p.n_iter) == (6.0, 0.05, 8000)  # calibrated from the spec's 2000
    assert p.gamma(8600) == pytest.approx(1.1 * math.sqrt(3 * 8600 / math.pi))
    m = MMDRRTParams()
    assert (m.p_goal, m.p_ellipse, 1 - m.p_goal - m.p_ellipse) == pytest.approx((0.15, 0.35, 0.5))
    assert (m.ellipse_factor, m.ellipse_growth, m.growth_every, m.min_ellipse_cells) == \
        (1.5, 1.25, 500, 20)
    assert (m.eta_min, m.eta_max, m.density_window, m.rho_ref, m.max_iter) == \
        (2.0, 10.0, 11, 0.5, 5000)


@pytest.mark.parametrize("name", list(PLANNERS))
def test_solves_open_map(open_map, name):
    grid, poses = open_map
    res = run(make(name), grid, poses)
    assert res.status == "ok" and res.failure_reason is None
    assert validate_mission(grid, poses, [leg.waypoints for leg in res.legs]).valid
    # on an open map the shortcut leaves the straight segment
    for leg, a, b in zip(res.legs, poses[:-1], poses[1:], strict=True):
        assert leg.waypoints.tolist() == [a.tolist(), b.tolist()]


@pytest.mark.parametrize("name", list(PLANNERS))
def test_solves_rooms_mission_with_counters(rooms, name):
    grid, poses = rooms
    res = run(make(name), grid, poses, seed=3)
    assert res.status == "ok"
    assert validate_mission(grid, poses, [leg.waypoints for leg in res.legs]).valid
    c = res.counters
    sizes = [leg.diagnostics["tree_size"] for leg in res.legs]
    iters = [leg.diagnostics["iterations"] for leg in res.legs]
    assert c.nodes_resident_max == max(sizes)
    assert c.search_expansions == sum(iters) == res.diagnostics["iterations"]
    assert c.collision_checks == sum(leg.collision_checks for leg in res.legs) > 0
    for leg in res.legs:
        assert leg.raw_length >= leg.length - 1e-9
        assert leg.length == pytest.approx(float(np.hypot(*np.diff(leg.waypoints, axis=0).T)
                                                 .sum()))
    if name == "rrt-star":
        assert iters == [RRTStarParams().n_iter] * len(res.legs)
        assert all("rewires" in leg.diagnostics for leg in res.legs)


@pytest.mark.parametrize("name", list(PLANNERS))
def test_deterministic_under_a_fixed_seed(rooms, name):
    grid, poses = rooms
    a, b = (run(make(name), grid, poses, seed=11) for _ in range(2))
    assert waypoints(a) == waypoints(b)
    assert a.counters == b.counters


@pytest.mark.parametrize("name", list(PLANNERS))
def test_tiny_iteration_budget_fails_with_iteration_limit(rooms, name):
    grid, poses = rooms
    _, _, field = PLANNERS[name]
    res = run(make(name, **{field: 3}), grid, poses)
    assert res.status == "failed" and res.failure_reason == "iteration_limit"
    assert len(res.legs) == len(poses) - 1  # later legs are still attempted
    for leg in res.legs:
        assert leg.diagnostics["iterations"] <= 3
        if not leg.success:
            assert leg.failure_reason == "iteration_limit" and len(leg.waypoints) == 0


@pytest.mark.parametrize("name", list(PLANNERS))
def test_past_deadline_times_out(rooms, name):
    grid, poses = rooms
    res = run(make(name), grid, poses, deadline_s=-1.0)
    assert res.status == "timeout" and res.failure_reason == "deadline"
    assert res.legs == []


@pytest.mark.parametrize("name", list(PLANNERS))
def test_deadline_interrupts_a_long_leg(split, name):
    _, _, field = PLANNERS[name]
    planner = make(name, **{field: 10_000_000})  # would run for minutes on a disconnected leg
    res = run(planner, split, [[5, 5], [5, 35]], deadline_s=0.05)
    assert res.status == "timeout" and res.failure_reason == "deadline"
    assert len(res.legs) == 1 and res.legs[0].failure_reason == "deadline"


@pytest.mark.parametrize(("family", "mission"), [("rooms", 3), ("regular", 1)])
def test_rrt_star_length_does_not_grow_with_iterations(family, mission):
    grid = generate_map(family, 0).grid
    poses = generate_mission(grid, "random", 3, mission).poses[:2]
    raw, delivered = {}, {}
    for n_iter in (300, 1500):
        runs = [run(make("rrt-star", n_iter=n_iter), grid, poses, seed=seed) for seed in range(4)]
        assert all(r.status == "ok" for r in runs)
        raw[n_iter] = [r.legs[0].raw_length for r in runs]
        delivered[n_iter] = sum(r.legs[0].length for r in runs)
    # the 300-iteration samples are a prefix of the 1500-iteration ones: anytime per seed
    assert all(b <= a + 1e-9 for a, b in zip(raw[300], raw[1500], strict=True))
    assert delivered[1500] <= delivered[300]


@pytest.mark.parametrize("name", list(PLANNERS))
def test_every_delivered_leg_validates(name):
    grid = generate_map("rooms", 1).grid
    for seed in range(3):
        poses = generate_mission(grid, "random", 4, seed).poses
        res = run(make(name), grid, poses, seed=seed)
        for j, leg in enumerate(res.legs):
            if leg.success:
                assert validate_mission(grid, poses[j:j + 2], [leg.waypoints]).valid


@pytest.mark.parametrize("name", list(PLANNERS))
def test_disconnected_pair_fails_cleanly(split, name):
    _, _, field = PLANNERS[name]
    poses = np.array([[5, 5], [25, 10], [5, 35], [20, 30]])
    res = run(make(name, **{field: 600}), split, poses)
    assert res.status == "failed" and res.failure_reason == "iteration_limit"
    assert [leg.success for leg in res.legs] == [True, False, True]
    bad = res.legs[1]
    assert bad.failure_reason == "iteration_limit" and len(bad.waypoints) == 0
    assert math.isnan(bad.length)
    assert validate_mission(split, poses[2:], [res.legs[2].waypoints]).valid


@pytest.mark.parametrize("name", list(PLANNERS))
def test_repeated_pose_gives_a_single_point_leg(open_map, name):
    grid, _ = open_map
    poses = np.array([[3, 3], [3, 3], [10, 20]])
    res = run(make(name), grid, poses)
    assert res.status == "ok"
    assert res.legs[0].waypoints.tolist() == [[3, 3]] and res.legs[0].length == 0.0


def test_density_step_map_range():
    grid = generate_map("rooms", 0).grid
    steps = density_step_map(grid, MMDRRTParams())
    assert steps.shape == grid.shape
    assert steps.min() >= 2.0 and steps.max() <= 10.0
    open_grid = OccupancyGrid(np.ones((40, 40), dtype=bool))
    open_steps = density_step_map(open_grid, MMDRRTParams())
    assert open_steps[20, 20] == pytest.approx(10.0)
    assert open_steps[0, 0] < open_steps[20, 20]  # the border counts as occupied


def _edges_ok(grid, tree, eta):
    """Every tree edge is free, at most eta (+ rounding) long, and costs add up."""
    for v in range(1, tree.size):
        p = tree.parent[v]
        (r0, c0), (r1, c1) = tree.nodes[p], tree.nodes[v]
        d = math.hypot(r1 - r0, c1 - c0)
        assert segment_free(grid.free, r0, c0, r1, c1)
        assert d <= eta + math.sqrt(0.5) + 1e-9
        assert tree.cost[v] == pytest.approx(tree.cost[p] + d, abs=1e-9)


def test_rrt_kernel_tree_is_consistent(rooms):
    grid, _ = rooms
    cells = free_cells(grid)
    rng = np.random.default_rng(0)
    s, t = cells[0], cells[-1]
    tree = Tree.rooted(grid.shape, 2002, tuple(s))
    steps = np.full(grid.shape, 6.0)
    for _ in range(4):
        rrt_chunk(grid.free, tree.nodes, tree.parent, tree.cost, tree.slot, steps,
                  goal_biased_samples(rng, cells, t, 0.1), int(t[0]), int(t[1]), tree.stats)
    assert (tree.slot >= 0).sum() == tree.stats[N_NODES]
    _edges_ok(grid, tree, 6.0)


def test_rrt_star_kernel_keeps_costs_and_children_consistent(rooms):
    grid, _ = rooms
    cells = free_cells(grid)
    rng = np.random.default_rng(1)
    s, t = cells[10], cells[-10]
    tree = Tree.rooted(grid.shape, 1502, tuple(s))
    gamma = RRTStarParams().gamma(grid.free_count)
    for _ in range(6):
        rrt_star_chunk(grid.free, tree.nodes, tree.parent, tree.cost, tree.child, tree.sibling,
                       tree.slot, tree.cand, goal_biased_samples(rng, cells, t, 0.05),
                       int(t[0]), int(t[1]), 6.0, gamma, tree.stats)
    assert tree.stats[2] > 0  # some rewires happened
    _edges_ok(grid, tree, 6.0)
    seen = np.zeros(tree.size, dtype=int)
    for p in range(tree.size):
        u = tree.child[p]
        while u >= 0:
            assert tree.parent[u] == p
            seen[u] += 1
            u = tree.sibling[u]
    assert seen[0] == 0 and (seen[1:] == 1).all()


def test_mmd_sampler_mixes_goal_ellipse_and_uniform_modes(rooms):
    grid, _ = rooms
    planner = MMDRRTPlanner()
    ctx = planner._prepare(grid, TimeBreakdown())
    cells = ctx.cells
    s, t = cells[len(cells) // 3], cells[2 * len(cells) // 3]
    sample = planner._sampler(ctx, s, t)
    rng = np.random.default_rng(0)
    draws = np.vstack([sample(rng, 0) for _ in range(40)])
    at_goal = (draws == t).all(axis=1).mean()
    focal = np.hypot(*(draws - s).T) + np.hypot(*(draws - t).T)
    inside = (focal <= 1.5 * np.hypot(*(t - s))).mean()
    uniform_inside = (np.hypot(*(cells - s).T) + np.hypot(*(cells - t).T)
                      <= 1.5 * np.hypot(*(t - s))).mean()
    assert at_goal == pytest.approx(0.15, abs=0.03)
    assert inside >= at_goal + 0.35 - 0.04 + 0.5 * uniform_inside - 0.04
    grown = np.vstack([sample(rng, 1000) for _ in range(40)])  # two growth steps: c x 1.5625
    focal = np.hypot(*(grown - s).T) + np.hypot(*(grown - t).T)
    assert (focal <= 1.5 * np.hypot(*(t - s))).mean() < inside - 0.05
    assert (focal <= 1.5 * 1.25 ** 2 * np.hypot(*(t - s))).mean() >= 0.15 + 0.35 - 0.04
