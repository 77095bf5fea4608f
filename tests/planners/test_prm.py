"""PRM, PRM* and PRM-Rebuild: ceilings, determinism, k rules, validated paths."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mira.evaluate.mission import evaluate_mission
from mira.grid.families import generate_map
from mira.grid.missions import generate_mission
from mira.planners.prm import prm_star_k, unique_poses


@pytest.fixture(scope="module")
def rooms():
    grid = generate_map("rooms", 1).grid
    return grid, generate_mission(grid, "distributed", 6, 0).poses


def test_prm_star_k_matches_the_spec_table():
    table = {40: 16, 70: 18, 72: 18, 100: 19, 120: 20, 150: 21, 168: 21, 250: 23, 400: 25,
             420: 25}
    assert {n: prm_star_k(n) for n in table} == table


@pytest.mark.parametrize("alg", ["prm", "prm-star", "prm-rebuild"])
def test_ceiling_respected_paths_valid_and_deterministic(rooms, alg):
    grid, poses = rooms
    runs = [evaluate_mission(grid, poses, alg, np.random.default_rng(7), node_ceiling=120)
            for _ in range(2)]
    a, b = runs
    assert a.result.counters.nodes_resident_max <= 120
    assert [leg.waypoints.tolist() for leg in a.result.legs] == \
        [leg.waypoints.tolist() for leg in b.result.legs]
    if a.result.success:
        assert a.validated and a.validation.valid
    assert a.result.counters.collision_checks > 0


def test_more_nodes_connect_more_missions():
    grid = generate_map("rooms", 2).grid
    ok = {60: 0, 400: 0}
    for mi in range(6):
        poses = generate_mission(grid, "random", 6, mi).poses
        for n in ok:
            ev = evaluate_mission(grid, poses, "prm", np.random.default_rng(mi), node_ceiling=n)
            ok[n] += ev.validated
    assert ok[400] > ok[60]


def test_ceiling_below_endpoints_fails_cleanly(rooms):
    grid, poses = rooms
    ev = evaluate_mission(grid, poses, "prm", np.random.default_rng(0), node_ceiling=3)
    assert ev.result.status == "failed"
    assert ev.result.failure_reason == "ceiling_below_endpoints"
    assert not ev.validated


def test_prm_rebuild_builds_one_roadmap_per_leg(rooms):
    grid, poses = rooms
    ev = evaluate_mission(grid, poses, "prm-rebuild", np.random.default_rng(0),
                          node_ceiling=100)
    c = ev.result.counters
    assert c.nodes_initial == 100 and c.nodes_resident_max == 100
    assert c.nodes_added == 100 * (len(poses) - 2)


@pytest.mark.parametrize("alg", ["prm", "prm-star", "prm-rebuild", "mira-prm",
                                 "structure-prm"])
def test_accepted_neighbour_override_reaches_every_roadmap_planner(rooms, alg):
    # docs/fidelity.md F1: "k nearest" read as accepted edges is one override for them all.
    grid, poses = rooms
    runs = {rule: evaluate_mission(grid, poses, alg, np.random.default_rng(3), node_ceiling=60,
                                   overrides={"neighbours": rule})
            for rule in ("candidates", "accepted")}
    cand, acc = runs["candidates"], runs["accepted"]
    if acc.result.success:
        assert acc.validated
    assert acc.result.counters.nodes_resident_max <= 60
    if alg != "prm-rebuild" and alg != "mira-prm":  # same nodes, so a superset of edges
        assert acc.result.counters.edges >= cand.result.counters.edges


@settings(max_examples=60)
@given(st.lists(st.tuples(st.integers(0, 5), st.integers(0, 5)), min_size=1, max_size=30))
def test_unique_poses_keeps_first_visits_in_order(cells):
    """The reserved nodes: each distinct pose once, in first-visit order (numpy's definition)."""
    poses = np.array(cells, dtype=np.int64)
    _, first = np.unique(poses, axis=0, return_index=True)
    assert np.array_equal(unique_poses(poses), poses[np.sort(first)])
