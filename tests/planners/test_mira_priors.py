"""MIRA-PRM prior fields (geometry, mission flow, inspection) and their PMF mixture."""

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mira.grid.occupancy import OccupancyGrid
from mira.planners.mira_prm.guides import leg_guide, mission_guides
from mira.planners.mira_prm.priors import (
    PriorConfig,
    build_priors,
    free_run_width,
    geometry_field,
    inspection_field,
    mission_flow_field,
    mixture,
)

DIRECTIONS = ((0, 1, 1.0), (1, 0, 1.0), (1, 1, math.sqrt(2)), (1, -1, math.sqrt(2)))


def brute_run_width(free: np.ndarray) -> np.ndarray:
    """Walk both ways from every free cell in each direction and take the shortest run."""
    h, w = free.shape
    out = np.zeros((h, w))
    for r, c in itertools.product(range(h), range(w)):
        if not free[r, c]:
            continue
        best = math.inf
        for dr, dc, scale in DIRECTIONS:
            n = 1
            for sign in (1, -1):
                rr, cc = r + sign * dr, c + sign * dc
                while 0 <= rr < h and 0 <= cc < w and free[rr, cc]:
                    n += 1
                    rr, cc = rr + sign * dr, cc + sign * dc
            best = min(best, n * scale)
        out[r, c] = best
    return out


@st.composite
def grids(draw, max_h=12, max_w=12):
    h = draw(st.integers(1, max_h))
    w = draw(st.integers(1, max_w))
    density = draw(st.floats(0.0, 0.6))
    seed = draw(st.integers(0, 2**31 - 1))
    return np.random.default_rng(seed).random((h, w)) >= density


@given(grids())
@settings(max_examples=50)
def test_free_run_width_equals_brute_force(free):
    assert np.allclose(free_run_width(free), brute_run_width(free))


def _door_map() -> OccupancyGrid:
    """A 40x80 room split by a wall at column 40 with a 3-cell door at rows 18-20."""
    free = np.ones((40, 80), dtype=bool)
    free[:, 40] = False
    free[18:21, 40] = True
    return OccupancyGrid(free)


def _mission_map() -> tuple[OccupancyGrid, np.ndarray]:
    free = np.ones((30, 40), dtype=bool)
    free[12, 5:35] = False
    free[20:24, 30:34] = False
    poses = np.array([[2, 2], [27, 37], [4, 36], [26, 3], [2, 2]])
    return OccupancyGrid(free), poses


def test_geometry_field_range_and_support():
    grid = _door_map()
    g = geometry_field(grid)
    assert g.min() >= 0 and g.max() == pytest.approx(1.0)
    assert np.all(g[~grid.free] == 0) and np.all(g[grid.free] > 0)


def test_geometry_field_peaks_near_d0_off_an_open_wall():
    grid = _door_map()
    g = geometry_field(grid)
    profile = g[0:20, 20]  # from the top border down, in the open left room
    assert int(np.argmax(profile)) == 1  # clearance 2 = d0 (row 0 has clearance 1)
    assert grid.clearance[1, 20] == pytest.approx(2.0)
    assert profile[1] > profile[0] and profile[1] > profile[5]


def test_narrowness_reading_rates_the_door_above_open_walls():
    # The spec's first reading (lam = 0.25, docs/fidelity.md F3), still an override.
    grid = _door_map()
    g = geometry_field(grid, PriorConfig(lam=0.25))
    door = g[18:21, 40].max()
    open_wall = g[5:15, 36:39].max()  # the wall band away from the door
    assert door > open_wall
    assert door == pytest.approx(1.0)


def test_adopted_band_reading_puts_walls_and_doors_in_the_raised_k_bands():
    # lam = 1 (the default): g is the clearance band, so the cells near structure (the door
    # and the open walls alike) are in the paper's high / intermediate geometry bands.
    grid = _door_map()
    g = geometry_field(grid)
    band = np.exp(-((grid.clearance - 2.0) ** 2) / (2 * 1.5**2))
    np.testing.assert_allclose(g[grid.free], band[grid.free] / band[grid.free].max())
    assert g[18:21, 40].max() > 0.8  # the door
    assert g[5:15, 38].min() > 0.8  # clearance 2 beside the open wall
    assert g[20, 20] < 0.55  # open space, far from structure: k0


def test_mission_flow_higher_on_a_corridor_used_twice():
    free = np.zeros((21, 40), dtype=bool)
    free[3:6, 2:38] = True  # top corridor
    free[15:18, 2:38] = True  # bottom corridor, disconnected from the top one
    grid = OccupancyGrid(free)
    guides = [leg_guide(grid, (4, 3), (4, 36)), leg_guide(grid, (4, 36), (4, 3)),
              leg_guide(grid, (16, 3), (16, 36))]
    assert all(g.feasible for g in guides)
    f_m = mission_flow_field(grid, guides, PriorConfig())
    assert np.all(f_m[~free] == 0) and f_m.min() >= 0
    top, bottom = f_m[4, 15:25].mean(), f_m[16, 15:25].mean()
    assert top > 1.5 * bottom > 0


def test_mission_flow_is_zero_without_feasible_guides():
    free = np.ones((10, 10), dtype=bool)
    free[5, :] = False
    grid = OccupancyGrid(free)
    f_m = mission_flow_field(grid, [leg_guide(grid, (1, 1), (8, 8))], PriorConfig())
    assert not f_m.any()


def test_inspection_support_stays_out_from_behind_a_wall():
    free = np.ones((40, 40), dtype=bool)
    free[:36, 15] = False  # thin wall; the way round is far outside the window
    grid = OccupancyGrid(free)
    q = (6, 13)
    f_i = inspection_field(grid, np.array([q]), np.zeros(free.shape), PriorConfig())
    assert f_i[6, 16] == 0.0 and f_i[6, 17] == 0.0
    assert f_i[6, 14] > 0 and f_i[q] == pytest.approx(1.0)
    assert np.all(f_i[~free] == 0)
    sigma = max(2.0, min(6.0, 0.8 * grid.clearance[q]))
    support = np.argwhere(f_i > 0)
    assert np.all(np.linalg.norm(support - np.array(q), axis=1) <= 3 * sigma + 1e-9)


def test_inspection_uses_unique_poses_and_suppression():
    grid, poses = _mission_map()
    zeros = np.zeros(grid.free.shape)
    cfg = PriorConfig()
    raw = inspection_field(grid, poses, zeros, cfg)
    assert np.array_equal(raw, inspection_field(grid, np.unique(poses, axis=0), zeros, cfg))
    f_m = mission_flow_field(grid, mission_guides(grid, poses), cfg)
    supp = inspection_field(grid, poses, f_m, cfg)
    assert np.all(supp <= raw + 1e-12) and np.all(supp >= 0)
    expect = raw * (1 - cfg.gamma_s * f_m / f_m.max())
    assert np.allclose(supp, expect)


ALL_FLAGS = list(itertools.product([False, True], repeat=3))


@pytest.mark.parametrize("flags", ALL_FLAGS)
def test_pmf_is_valid_for_every_prior_combination(flags):
    grid, poses = _mission_map()
    cfg = PriorConfig(*flags)
    pri = build_priors(grid, poses, mission_guides(grid, poses), cfg)
    assert abs(pri.p.sum() - 1.0) <= 1e-9
    assert np.all(pri.p[grid.free] > 0) and np.all(pri.p[~grid.free] == 0)
    assert pri.g.max() == pytest.approx(1.0), "g is always computed (adaptive k needs it)"
    names = {n for n, on in zip(("geometry", "mission_flow", "inspection"), flags,
                                strict=True) if on}
    assert set(pri.active_weights) == names
    assert all(m == pytest.approx(1.0) for m in pri.masses.values())
    if not flags[1]:
        assert not pri.f_m.any()
    if not flags[2]:
        assert not pri.f_i.any()
    if not any(flags):
        assert np.allclose(pri.p[grid.free], 1.0 / grid.free_count)


@pytest.mark.parametrize(
    ("flags", "expected"),
    [
        ((True, True, True), {"geometry": 0.24, "mission_flow": 0.54, "inspection": 0.22}),
        ((True, False, False), {"geometry": 1.0}),
        ((True, False, True), {"geometry": 0.522, "inspection": 0.478}),
        ((False, True, True), {"mission_flow": 0.711, "inspection": 0.289}),
        ((True, True, False), {"geometry": 0.308, "mission_flow": 0.692}),
        ((False, False, False), {}),
    ],
)
def test_weight_renormalisation_matches_the_variant_table(flags, expected):
    grid, poses = _mission_map()
    pri = build_priors(grid, poses, mission_guides(grid, poses), PriorConfig(*flags))
    assert {k: round(v, 3) for k, v in pri.active_weights.items()} == expected
    assert sum(pri.active_weights.values()) == pytest.approx(1.0 if expected else 0.0)


def test_mixture_formula_and_zero_mass_prior_dropped():
    grid = OccupancyGrid(np.ones((4, 5), dtype=bool))
    a = np.arange(20, dtype=float).reshape(4, 5)
    fields = {"geometry": a, "inspection": np.zeros((4, 5))}
    p, active, masses = mixture(grid, fields, {"geometry": 0.24, "inspection": 0.22}, 0.15)
    assert active == {"geometry": 1.0}
    assert masses == {"geometry": pytest.approx(1.0), "inspection": 0.0}
    assert np.allclose(p, 0.15 / 20 + 0.85 * a / a.sum())


def test_mixture_without_priors_is_uniform_whatever_eps():
    free = np.ones((4, 5), dtype=bool)
    free[0, 0] = False
    grid = OccupancyGrid(free)
    p, active, _ = mixture(grid, {}, {}, 0.9)
    assert active == {} and p[0, 0] == 0 and np.allclose(p[free], 1 / 19)


def test_build_priors_is_deterministic():
    grid, poses = _mission_map()
    a = build_priors(grid, poses, mission_guides(grid, poses))
    grid2 = OccupancyGrid(grid.free.copy())
    b = build_priors(grid2, poses, mission_guides(grid2, poses))
    for name in ("g", "f_m", "f_i", "p"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
    assert a.active_weights == b.active_weights
