"""OMPL's planners under MIRA's protocol (mira.planners.ompl_adapter; docs/ompl.md)."""

import importlib
import sys
import time
from dataclasses import fields

import numpy as np
import pytest

pytest.importorskip("ompl")

from mira.grid.occupancy import OccupancyGrid  # noqa: E402
from mira.planners.base import REASON_CEILING, Budget, MapUpdate  # noqa: E402
from mira.planners.geometry.collision import segment_free  # noqa: E402
from mira.planners.registry import apply_overrides  # noqa: E402
from mira.validate.validator import validate_mission  # noqa: E402

A = importlib.import_module("mira.planners.ompl_adapter")

CLASSES = [A.OmplPRM, A.OmplPRMstar, A.OmplRRTConnect, A.OmplRRTstar, A.OmplBITstar]
IDS = [c.__name__ for c in CLASSES]


def free_grid() -> OccupancyGrid:
    free = np.ones((30, 40), dtype=bool)
    return OccupancyGrid(free, name="free")


def gap_grid() -> OccupancyGrid:
    """Three walls, each with one 1-cell gap at alternating ends (a narrow zigzag)."""
    free = np.ones((40, 60), dtype=bool)
    for col, gap_row in ((15, 2), (30, 37), (45, 2)):
        free[:, col] = False
        free[gap_row, col] = True
    return OccupancyGrid(free, name="gaps")


def run(planner, grid, poses, seed=0, ceiling=None, seconds=20.0):
    return planner.plan_mission(grid, np.asarray(poses), np.random.default_rng(seed),
                                Budget(ceiling), time.perf_counter() + seconds)


def claimed_legs_valid(grid, poses, result) -> tuple[int, int]:
    """(successful legs, of which invalid) under the independent validator."""
    poses = np.asarray(poses)
    ok = bad = 0
    for j, leg in enumerate(result.legs):
        if not leg.success:
            continue
        ok += 1
        report = validate_mission(grid, poses[j:j + 2], [leg.waypoints])
        bad += not report.valid
    return ok, bad


def fast(cls):
    """A planner with short optimisation budgets (the tests' time limit)."""
    p = cls()
    if cls in (A.OmplPRMstar, A.OmplRRTstar, A.OmplBITstar):
        p.time_per_leg_s = 0.05
    return p


@pytest.mark.parametrize("cls", CLASSES, ids=IDS)
def test_declared_contract(cls):
    p = cls()
    assert isinstance(cls.honours_ceiling, bool) and cls.accepts_updates is False
    assert cls.honours_ceiling == (cls in (A.OmplPRM, A.OmplPRMstar))
    assert cls.description and "\n" not in cls.description
    assert cls.plugin_version.startswith(f"ompl {A.OMPL_VERSION}")
    assert p.name.startswith("ompl-") and p.profile == "default"
    assert "time_per_leg_s" in {f.name for f in fields(p)}
    with pytest.raises(ValueError):
        p.plan_mission(free_grid(), np.array([[1, 1], [5, 5]]), np.random.default_rng(0),
                       Budget(), time.perf_counter() + 5,
                       [MapUpdate(0, np.array([[2, 2]]))])


@pytest.mark.parametrize("cls", CLASSES, ids=IDS)
def test_free_mission_solves_and_validates(cls):
    grid = free_grid()
    poses = [[2, 2], [27, 37], [2, 37], [15, 20]]
    r = run(fast(cls), grid, poses)
    assert r.success, (r.status, r.failure_reason)
    report = validate_mission(grid, np.asarray(poses), [leg.waypoints for leg in r.legs])
    assert report.valid
    assert r.counters.collision_checks > 0
    for leg in r.legs:
        assert leg.waypoints.dtype == np.int64
        assert np.isclose(leg.length, np.hypot(*np.diff(leg.waypoints, axis=0).T).sum())
        assert len(leg.waypoints) == 2  # free map: the shortcut leaves the straight segment


@pytest.mark.parametrize("cls", CLASSES, ids=IDS)
def test_narrow_gaps_no_invalid_claims(cls):
    grid = gap_grid()
    poses = [[20, 5], [20, 55], [5, 22], [35, 50], [20, 5]]
    r = run(fast(cls), grid, poses, seed=3)
    ok, bad = claimed_legs_valid(grid, poses, r)
    assert bad == 0
    if cls in (A.OmplPRM, A.OmplRRTConnect):
        assert ok == len(poses) - 1, [leg.failure_reason for leg in r.legs]


def test_cell_geometry_uses_the_exact_segment_test():
    grid = gap_grid()
    g = A.CellGeometry(grid)
    s, t = g.state(np.array([2, 14])), g.state(np.array([2, 16]))
    assert g.validator.checkMotion(s, t) == segment_free(grid.free, 2, 14, 2, 16) is True
    u = g.state(np.array([3, 16]))
    assert g.validator.checkMotion(s, u) == segment_free(grid.free, 2, 14, 3, 16) is False
    near = g.space.allocState()
    near[0], near[1] = 2.49, 15.4  # inside cell (2, 15), the gap
    assert A.cell_of(near) == (2, 15) and g.is_valid(near)
    near[0] = 2.51  # cell (3, 15): the wall
    assert A.cell_of(near) == (3, 15) and not g.is_valid(near)
    assert g.checks == 2


@pytest.mark.parametrize("cls", [A.OmplPRM, A.OmplPRMstar], ids=["OmplPRM", "OmplPRMstar"])
def test_ceiling_binds_milestones(cls):
    grid = gap_grid()
    poses = [[20, 5], [20, 55], [5, 22], [35, 50]]
    ceiling = 40
    p = fast(cls)
    r = run(p, grid, poses, ceiling=ceiling)
    assert r.counters.nodes_resident_max <= ceiling
    assert r.counters.nodes_initial + r.counters.nodes_added <= ceiling
    ok, bad = claimed_legs_valid(grid, poses, r)
    assert bad == 0
    # too small for the start and goal milestones of every leg: refused before planning
    r = run(cls(), grid, poses, ceiling=5)
    assert r.status == "failed" and r.failure_reason == REASON_CEILING and not r.legs


def test_prm_without_ceiling_keeps_one_roadmap():
    grid = gap_grid()
    poses = [[20, 5], [20, 55], [20, 5], [20, 55]]
    r = run(A.OmplPRM(), grid, poses)
    assert r.success
    # later legs reuse the roadmap: they add their 2 pose milestones and (almost) nothing else
    assert r.counters.nodes_added <= 2 * 2 + A.OmplPRM().batch
    assert r.counters.edges > 0 and r.diagnostics["queries"] >= 3


@pytest.mark.parametrize("cls", [A.OmplPRM, A.OmplRRTConnect], ids=["OmplPRM", "OmplRRTConnect"])
def test_same_seed_same_paths(cls):
    grid = gap_grid()
    poses = [[20, 5], [20, 55], [5, 22]]
    a = run(cls(), grid, poses, seed=7)
    b = run(cls(), grid, poses, seed=7)
    assert a.success and b.success
    for x, y in zip(a.legs, b.legs, strict=True):
        assert np.array_equal(x.waypoints, y.waypoints)
    assert a.counters.nodes_resident_max == b.counters.nodes_resident_max


def test_overrides_reach_the_fields():
    p = A.OmplRRTstar()
    apply_overrides(p, {"time_per_leg_s": 0.02, "goal_bias": 0.1}, "ompl-rrt-star")
    assert p.time_per_leg_s == 0.02 and p.goal_bias == 0.1
    q = A.OmplPRM()
    apply_overrides(q, {"k": 15}, "ompl-prm")
    assert q.k == 15


def test_trivial_leg_and_deadline():
    grid = free_grid()
    r = run(A.OmplPRM(), grid, [[3, 3], [3, 3]])
    assert r.success and r.legs[0].waypoints.tolist() == [[3, 3]]
    r = A.OmplRRTstar().plan_mission(grid, np.array([[2, 2], [27, 37]]),
                                     np.random.default_rng(0), Budget(), time.perf_counter())
    assert r.status == "timeout"


def test_missing_ompl_names_the_extra(monkeypatch):
    for name in [n for n in sys.modules if n == "ompl" or n.startswith("ompl.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "ompl", None)
    with pytest.raises(ImportError, match=r"pip install 'mira\[ompl\]'"):
        A.import_ompl()
    monkeypatch.delitem(sys.modules, "mira.planners.ompl_adapter")
    with pytest.raises(ImportError, match=r"pip install 'mira\[ompl\]'"):
        importlib.import_module("mira.planners.ompl_adapter")
