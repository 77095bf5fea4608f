"""MIRA-PRM as a user relies on it: validated paths, ceilings, determinism, and its mechanisms.

The small batches here check orderings the paper reports (not its numbers): MIRA-PRM connects
more bottleneck missions than PRM at a 40-node ceiling, refinement stops on a repeated patrol,
and local repair adds far fewer nodes than a full rebuild.
"""

import time
import zlib
from dataclasses import replace

import numpy as np
import pytest

from mira.evaluate.mission import evaluate_mission
from mira.grid.families import generate_map
from mira.grid.missions import generate_mission
from mira.planners.base import Budget, MapUpdate
from mira.planners.mira_prm.config import VARIANTS, MiraConfig
from mira.planners.mira_prm.planner import MiraPRMPlanner
from mira.planners.registry import REGISTRY


def _rng(*fields):
    return np.random.default_rng([zlib.crc32(str(f).encode()) for f in fields])


@pytest.mark.parametrize(("ceiling", "n0"), [(72, 29), (120, 48), (168, 68), (115, 46),
                                             (40, 16)])
def test_matched_resident_rule(ceiling, n0):
    cfg = MiraConfig()
    assert cfg.initial_population(9, ceiling) == (n0, ceiling - n0)
    assert cfg.initial_population(7, 10) == (7, 3)  # endpoints first
    assert replace(cfg, feedback=False).initial_population(9, 40) == (40, 0)
    assert cfg.initial_population(7, None) == (420, 80)


def test_k_bands():
    assert MiraConfig().k_bands() == (8, 6, 5)


def test_every_variant_is_registered_with_a_description():
    for v in VARIANTS:
        assert v.name in REGISTRY and REGISTRY[v.name].description
    cfgs = {v.name: v.config for v in VARIANTS}
    assert cfgs["mission-static"] == cfgs["loo-feedback"] == cfgs["mission-only"]
    assert cfgs["uniform-prm"].adaptive_k is False and cfgs["uniform-prm"].feedback is False


@pytest.fixture(scope="module")
def rooms_missions():
    grid = generate_map("rooms", 4).grid
    return grid, [generate_mission(grid, p, 6, i).poses
                  for i, p in enumerate(["distributed", "random", "clustered", "cross-zone"])]


@pytest.mark.parametrize("alg", ["mira-prm", "feedback-only", "loo-structure", "mission-static"])
def test_paths_validate_and_ceiling_holds(rooms_missions, alg):
    grid, missions = rooms_missions
    for k, poses in enumerate(missions):
        ev = evaluate_mission(grid, poses, alg, _rng(alg, k), node_ceiling=72)
        c = ev.result.counters
        assert c.nodes_resident_max <= 72
        assert c.nodes_initial + c.nodes_added <= 72
        if ev.result.success:
            assert ev.validated, ev.validation
        assert len(ev.result.legs) == len(poses) - 1


def test_same_seed_same_waypoints(rooms_missions):
    grid, missions = rooms_missions
    a, b = (evaluate_mission(grid, missions[0], "mira-prm", _rng("d"), node_ceiling=120)
            for _ in range(2))
    assert [x.waypoints.tolist() for x in a.result.legs] == \
        [x.waypoints.tolist() for x in b.result.legs]
    assert a.result.counters == b.result.counters


def test_no_feedback_variants_never_add_nodes(rooms_missions):
    grid, missions = rooms_missions
    for alg in ("uniform-prm", "structure-prm", "mission-static"):
        ev = evaluate_mission(grid, missions[1], alg, _rng(alg), node_ceiling=60)
        assert ev.result.counters.nodes_added == 0
        assert ev.result.counters.nodes_initial == 60


def test_leg_diagnostics_are_recorded(rooms_missions):
    grid, missions = rooms_missions
    ev = evaluate_mission(grid, missions[0], "mira-prm", _rng("diag"), node_ceiling=120)
    for leg in ev.result.legs:
        for key in ("S", "Uf", "Es", "severe", "Dt", "Dev", "SL", "score", "tau_eff", "gate",
                    "rounds", "batches", "evidence_types", "nodes_added", "cooldown_set"):
            assert key in leg.diagnostics
        assert 0.0 <= leg.diagnostics["score"] <= 1.0
    assert ev.result.diagnostics["h"] == pytest.approx(np.sqrt(grid.free_count / 48))


def test_mira_beats_prm_on_the_bottleneck_at_40_nodes():
    grid = generate_map("bottleneck", 0).grid
    wins = {"mira-prm": 0, "prm": 0}
    for mi in range(20):
        poses = generate_mission(grid, "random", 8, mi).poses
        for alg in wins:
            for seed in range(3):
                ev = evaluate_mission(grid, poses, alg, _rng(alg, mi, seed), node_ceiling=40)
                wins[alg] += ev.validated
    assert wins["mira-prm"] > wins["prm"], wins


def test_refinement_stops_on_a_repeated_patrol():
    grid = generate_map("bottleneck", 0).grid
    planner = MiraPRMPlanner("mira-prm", replace(MiraConfig(), n0_dev=70))
    added = np.zeros(48)
    for mi in range(4):
        patrol = generate_mission(grid, "distributed", 7, mi).poses
        seq = np.vstack([np.tile(patrol, (6, 1)), patrol[:1]])
        for seed in range(2):
            res = planner.plan_mission(grid, seq, _rng("patrol", mi, seed), Budget(None),
                                       time.perf_counter() + 60)
            assert len(res.legs) == 48
            added += [leg.nodes_added for leg in res.legs]
    assert added[:8].sum() > 0, "the first epoch refines"
    assert added[24:].sum() <= 0.1 * added[:8].sum(), added


def test_local_repair_adds_far_fewer_nodes_than_a_rebuild():
    gm = generate_map("gate-closure", 0)
    for name in ("gate-lower", "pcs-aisle"):
        poses = generate_mission(gm.grid, "cross-zone", 8, 1, keep_out=gm.keep_out).poses
        update = [MapUpdate(4, gm.closures[name], name)]
        runs = {prof: evaluate_mission(gm.grid, poses, "mira-prm", _rng(name), profile=prof,
                                       updates=update)
                for prof in ("default", "full-rebuild")}
        local, rebuild = runs["default"], runs["full-rebuild"]
        assert local.validated and rebuild.validated
        ev_l, ev_r = local.result.events[0], rebuild.result.events[0]
        assert ev_l["method"] == "local-repair" and ev_r["method"] == "full-rebuild"
        assert ev_r["nodes_added"] >= 420
        assert ev_l["nodes_added"] < 0.25 * ev_r["nodes_added"]
        assert ev_l["collision_checks"] < ev_r["collision_checks"]


def test_paths_after_a_closure_avoid_the_closed_cells():
    gm = generate_map("gate-closure", 0)
    cells = gm.closures["gate-upper"]
    poses = generate_mission(gm.grid, "cross-zone", 6, 3, keep_out=gm.keep_out).poses
    ev = evaluate_mission(gm.grid, poses, "mira-prm", _rng("closed"),
                          updates=[MapUpdate(2, cells, "gate-upper")])
    assert ev.validated
    closed = gm.grid.with_blocked(cells)
    from mira.validate.validator import validate_mission

    later = validate_mission(closed, poses[2:], [leg.waypoints for leg in ev.result.legs[2:]])
    assert later.valid
