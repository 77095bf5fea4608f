"""MIRA-PRM's pointwise prior fields and exact samplers against the dense reference (priors.py)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mira.grid.families import generate_map
from mira.grid.missions import generate_mission
from mira.grid.occupancy import OccupancyGrid
from mira.planners.mira_prm import fields as F
from mira.planners.mira_prm import flow as FL
from mira.planners.mira_prm.config import MiraConfig
from mira.planners.mira_prm.guides import mission_guides
from mira.planners.mira_prm.priors import PriorConfig, build_priors, geometry_field
from mira.planners.mira_prm.sampler import build_mission_priors
from mira.planners.mira_prm.sampling import k_field

DEV_LAYOUTS = ("regular", "cross-zone", "bottleneck")


def _grid(free: np.ndarray) -> OccupancyGrid:
    return OccupancyGrid(np.asarray(free, dtype=bool))


def _mission(family: str, seed: int = 0):
    grid = generate_map(family, seed).grid
    poses = generate_mission(grid, "cross-zone", 6, seed).poses
    d2 = F.edt_sq(grid.free)
    return grid, poses, d2, mission_guides(grid, poses, 2, d2)


def _blocks(a: np.ndarray, b: int = 4) -> np.ndarray:
    h, w = a.shape
    return a[: h // b * b, : w // b * b].reshape(h // b, b, w // b, b).sum(axis=(1, 3))


masks = st.integers(2, 14).flatmap(lambda h: st.integers(2, 14).flatmap(
    lambda w: st.lists(st.booleans(), min_size=h * w, max_size=h * w).map(
        lambda v: np.array(v, dtype=bool).reshape(h, w))))


@settings(max_examples=60, deadline=None)
@given(masks)
def test_integer_edt_matches_scipy_clearance(free):
    """The squared EDT is exact: its square root is the grid's (scipy) clearance, bit for bit."""
    grid = _grid(free)
    d2 = F.edt_sq(grid.free)
    assert np.array_equal(np.sqrt(d2.astype(float)), grid.clearance)


@settings(max_examples=40, deadline=None)
@given(masks, st.lists(st.tuples(st.integers(0, 13), st.integers(0, 13)), min_size=1,
                       max_size=6))
def test_closing_cells_updates_the_edt_exactly(free, cells):
    """After a closure the in-place update equals a full recomputation, and says what changed."""
    h, w = free.shape
    cells = np.unique(np.array([(r % h, c % w) for r, c in cells], dtype=np.int64), axis=0)
    d2 = F.edt_sq(free)
    before = d2.copy()
    changed = F.edt_sq_close(d2, cells)
    closed = free.copy()
    closed[cells[:, 0], cells[:, 1]] = False
    assert np.array_equal(d2, F.edt_sq(closed))
    expect = np.argwhere(before != d2)
    assert sorted(map(tuple, changed.tolist())) == sorted(map(tuple, expect.tolist()))


@pytest.mark.parametrize("family", DEV_LAYOUTS + ("rooms", "maze"))
def test_pointwise_geometry_matches_the_dense_field(family):
    """max g_raw and the adaptive-k bands equal the dense geometry field's on every cell."""
    grid, poses, d2, guides = _mission(family)
    mp = build_mission_priors(grid, d2, poses, guides)
    g = geometry_field(grid)
    cells = np.argwhere(grid.free)
    k_dense = k_field(g, MiraConfig())[cells[:, 0], cells[:, 1]]
    cfg = MiraConfig()
    assert np.array_equal(mp.k_for(cells, cfg.k_bands(), True), k_dense)
    raw = np.array([F.g_raw_at(grid.free, d2, r, c, mp.gp) for r, c in cells[::7]])
    np.testing.assert_allclose(raw / mp.gmax, g[cells[::7, 0], cells[::7, 1]], rtol=1e-12)


@pytest.mark.parametrize("shape", [(96, 128), (7, 5), (3, 40)])
def test_pointwise_flow_matches_the_dense_blur(shape):
    """f_m at every cell, reflect boundary included (maps narrower than the kernel too)."""
    rng = np.random.default_rng(3)
    free = rng.random(shape) > 0.2
    free[0, 0] = free[-1, -1] = True
    grid = _grid(free)
    d2 = F.edt_sq(grid.free)
    poses = np.array([[0, 0], [shape[0] - 1, shape[1] - 1], [0, 0]])
    guides = mission_guides(grid, poses, 2, d2)
    mp = build_mission_priors(grid, d2, poses, guides)
    ref = build_priors(grid, poses, guides)
    pointwise = np.array([[FL.flow_at(grid.free, mp.row_blur, r, c, mp.wts)
                           for c in range(shape[1])] for r in range(shape[0])])
    np.testing.assert_allclose(pointwise, ref.f_m, atol=1e-12)


@pytest.mark.parametrize("family", DEV_LAYOUTS)
def test_sampling_distribution_is_within_tv_005_of_the_dense_pmf(family):
    """The issue's bound: the sampler's PMF (analytically) and its draws (a 4x4-block histogram
    of 400,000 draws) against the exact dense mixture PMF, total variation at most 0.05."""
    grid, poses, d2, guides = _mission(family)
    mp = build_mission_priors(grid, d2, poses, guides)
    exact = build_priors(grid, poses, guides).p
    tv_pmf = 0.5 * np.abs(mp.dense_p() - exact).sum()
    assert tv_pmf <= 0.05
    draws = mp.draw(400_000, np.random.default_rng(11), np.zeros(grid.shape, dtype=bool),
                    replace=True)
    hist = np.zeros(grid.shape)
    np.add.at(hist, (draws[:, 0], draws[:, 1]), 1.0)
    tv_hist = 0.5 * np.abs(_blocks(hist / len(draws)) - _blocks(exact)).sum()
    assert tv_hist <= 0.05, (tv_pmf, tv_hist)


@pytest.mark.parametrize("flags", [(True, False, False), (False, True, False),
                                   (False, False, True), (False, False, False)])
def test_each_component_samples_its_own_pmf(flags):
    """Each field alone (eps 0; uniform when none) against its dense PMF."""
    grid, poses, d2, guides = _mission("cross-zone", 1)
    cfg = PriorConfig(*flags, eps=0.0 if any(flags) else 0.15)
    mp = build_mission_priors(grid, d2, poses, guides, cfg)
    exact = build_priors(grid, poses, guides, cfg).p
    draws = mp.draw(200_000, np.random.default_rng(5), np.zeros(grid.shape, dtype=bool),
                    replace=True)
    hist = np.zeros(grid.shape)
    np.add.at(hist, (draws[:, 0], draws[:, 1]), 1.0)
    assert 0.5 * np.abs(_blocks(hist / len(draws)) - _blocks(exact)).sum() <= 0.05


def test_without_replacement_is_deterministic_distinct_and_skips_taken_cells():
    """Same generator state, same cells; no repeats; reserved cells never drawn; region kept."""
    grid, poses, d2, guides = _mission("regular")
    mp = build_mission_priors(grid, d2, poses, guides)

    def draw(seed, region=None):
        taken = np.zeros(grid.shape, dtype=bool)
        taken[poses[:, 0], poses[:, 1]] = True
        return mp.draw(300, np.random.default_rng(seed), taken, region=region)

    a, b = draw(4), draw(4)
    assert np.array_equal(a, b) and len(a) == 300
    assert len(np.unique(a, axis=0)) == 300
    assert not {tuple(p) for p in poses.tolist()} & {tuple(c) for c in a.tolist()}
    assert grid.free[a[:, 0], a[:, 1]].all()
    region = np.zeros(grid.shape, dtype=bool)
    region[:20, :30] = grid.free[:20, :30]
    inside = draw(4, region)
    assert region[inside[:, 0], inside[:, 1]].all()


def test_exhausting_a_region_falls_back_to_the_dense_pmf():
    """Asking for more cells than a region holds returns each of its free cells once."""
    grid, poses, d2, guides = _mission("regular")
    mp = build_mission_priors(grid, d2, poses, guides)
    region = np.zeros(grid.shape, dtype=bool)
    region[40:44, 60:64] = True
    region &= grid.free
    taken = np.zeros(grid.shape, dtype=bool)
    cells = mp.draw(50, np.random.default_rng(0), taken, region=region)
    assert sorted(map(tuple, cells.tolist())) == sorted(map(tuple, np.argwhere(region).tolist()))
