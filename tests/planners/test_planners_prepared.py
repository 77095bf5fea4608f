"""Per-map preparation (planners.prepared, mira_prm.mapprep): correct, invisible to results.

What a user relies on: the cached per-map structures equal what they replace (clearance,
components, the coarse pyramid, the geometry normaliser, the free-cell sampler), a mission's
result does not depend on whether the cache was cold or warm, a changed map never reads a
stale structure, closures never modify what is cached, and every pooled scratch array comes
back in its fill state.
"""

import zlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

import mira.planners.mira_prm.guides as guides_mod
import mira.planners.mira_prm.mapprep as mapprep
import mira.planners.prepared as prep
from mira.evaluate.mission import evaluate_mission, fresh_grid, planning_call
from mira.grid.families import generate_map
from mira.grid.missions import generate_mission
from mira.grid.occupancy import FOUR_CONNECTED, OccupancyGrid
from mira.planners.base import MapUpdate
from mira.planners.mira_prm import fields
from mira.planners.mira_prm.guides import coarse_free, leg_guide, multires_guide, top_factor
from mira.planners.mira_prm.mapprep import MIRA_MAP, build_mira_map, geometry_max, mira_map
from mira.planners.mira_prm.priors import PriorConfig, free_run_width
from mira.planners.mira_prm.sampler import geometry_params
from mira.planners.prepared import (
    GridPool,
    PrepTiming,
    clear_cache,
    grid_pool,
    prep_timing,
    prepared,
)
from mira.planners.prm import FREE_INDEX, free_index, sample_uniform
from mira.planners.registry import get_spec
from mira.validate.validator import validate_mission

MIRA_PROFILES = tuple(get_spec("mira-prm").profiles)


def _rng(*keys) -> np.random.Generator:
    return np.random.default_rng([zlib.crc32(str(k).encode()) for k in keys])


def _pools_clean() -> bool:
    return all(p.is_clean() for p in prep._pools.values())


def _random_free(h: int, w: int, seed: int, mode: str, density: float) -> np.ndarray:
    """A small occupancy mask: salt noise, or axis-aligned blocked rectangles."""
    rng = np.random.default_rng(seed)
    if mode == "noise":
        return rng.random((h, w)) >= density
    free = np.ones((h, w), dtype=bool)
    for _ in range(int(density * 12)):
        r, c = int(rng.integers(0, h)), int(rng.integers(0, w))
        free[r:r + int(rng.integers(1, 9)), c:c + int(rng.integers(1, 9))] = False
    return free


grids = st.builds(
    lambda h, w, seed, mode, density: OccupancyGrid(_random_free(h, w, seed, mode, density)),
    st.integers(2, 40), st.integers(2, 40), st.integers(0, 2**31 - 1),
    st.sampled_from(["noise", "rects"]), st.sampled_from([0.0, 0.1, 0.3, 0.5, 0.9]))


def _same_partition(a: np.ndarray, b: np.ndarray) -> bool:
    """True when two label arrays (0 = blocked) define the same partition of the free cells."""
    if not np.array_equal(a == 0, b == 0):
        return False
    on = a != 0
    pairs = np.unique(np.stack([a[on], b[on]], axis=1), axis=0)
    return len(pairs) == len(np.unique(a[on])) == len(np.unique(b[on]))


def _dense_geometry_raw(grid: OccupancyGrid, cfg: PriorConfig) -> np.ndarray:
    """priors.geometry_field before its normalisation (the same expression, unnormalised)."""
    free = grid.free
    band = np.exp(-((grid.clearance - cfg.d0) ** 2) / (2.0 * cfg.sb**2))
    narrow = np.clip((cfg.w_ref - free_run_width(free)) / (cfg.w_ref - cfg.w_min), 0.0, 1.0)
    return np.where(free, band * (cfg.lam + (1.0 - cfg.lam) * narrow), 0.0)


# ----------------------------------------------------------- 1. prepared == direct computation


def _check_map_structures(grid: OccupancyGrid) -> None:
    mm = mira_map(grid)
    assert np.array_equal(mm.d2, fields.edt_sq(grid.free))
    np.testing.assert_allclose(np.sqrt(mm.d2.astype(np.float64)), grid.clearance, rtol=0,
                               atol=1e-9)
    assert _same_partition(mm.labels, grid.components[0])
    assert len(mm.levels) >= 1
    assert [lv.factor for lv in mm.levels] == [2 ** (i + 1) for i in range(len(mm.levels))]
    for lv in mm.levels:
        direct = coarse_free(grid.free, lv.factor)
        assert lv.free.shape == direct.shape
        assert np.array_equal(lv.free, direct), lv.factor
        ref, _ = ndimage.label(direct, structure=FOUR_CONNECTED)
        assert _same_partition(lv.labels, ref), lv.factor
        assert mm.level(lv.factor) is lv
        # each block's best cell is the row-major scan's first cell of largest clearance
        hc, wc = lv.free.shape
        direct_best = np.array([[guides_mod._block_best(mm.d2, lv.factor, i, j)
                                 for j in range(wc)] for i in range(hc)]).reshape(hc, wc, 2)
        table = np.stack([lv.best // grid.width, lv.best % grid.width], axis=-1)
        assert np.array_equal(table, direct_best), lv.factor
    # the cached object is what a fresh build gives
    fresh = build_mira_map(grid)
    assert np.array_equal(fresh.d2, mm.d2) and np.array_equal(fresh.labels, mm.labels)


@settings(max_examples=60, deadline=None)
@given(grids)
def test_prepared_map_equals_direct_computation(grid):
    _check_map_structures(grid)


@pytest.mark.parametrize("family", ["rooms", "bottleneck", "maze", "gate-closure"])
def test_prepared_map_on_generated_maps(family):
    grid = generate_map(family, 1).grid
    _check_map_structures(grid)
    assert [lv.factor for lv in mira_map(grid).levels] == [2, 4, 8]  # 96 x 128


def _check_geometry_max(grid: OccupancyGrid, cfg: PriorConfig) -> None:
    gp = geometry_params(cfg)
    mm = mira_map(grid)
    got = geometry_max(grid, mm.d2, gp)
    assert got == float(fields.g_raw_max(grid.free, mm.d2, gp))
    dense = _dense_geometry_raw(grid, cfg)
    expect = float(dense.max()) if dense.size else 0.0
    assert got == pytest.approx(expect, rel=1e-12, abs=1e-300)


@settings(max_examples=40, deadline=None)
@given(grids, st.sampled_from([1.0, 0.25, 0.0]))
def test_geometry_max_equals_the_dense_field_max(grid, lam):
    _check_geometry_max(grid, PriorConfig(lam=lam))


@pytest.mark.parametrize("family", ["rooms", "bottleneck", "cross-zone"])
def test_geometry_max_on_generated_maps(family):
    grid = generate_map(family, 2).grid
    _check_geometry_max(grid, PriorConfig())
    _check_geometry_max(grid, PriorConfig(lam=0.25))  # cached per prior setting, not shared


# ------------------------------------------------------- 2. same result cold and warm


@pytest.fixture(scope="module")
def rooms_mission():
    grid = generate_map("rooms", 4).grid
    return grid, generate_mission(grid, "cross-zone", 6, 0).poses


def _outcome(ev) -> tuple:
    res = ev.result
    events = [{k: v for k, v in e.items() if not k.endswith("_s")} for e in res.events]
    return (res.status, [leg.waypoints.tolist() for leg in res.legs],
            [leg.success for leg in res.legs], res.counters_dict(), events)


CASES = ([("mira-prm", p, None) for p in MIRA_PROFILES]
         + [("mira-prm", "default", {"multires": True}), ("prm", None, None),
            ("prm-star", None, None)])


@pytest.mark.parametrize("ceiling", [60, 120])
@pytest.mark.parametrize(("alg", "profile", "overrides"), CASES,
                         ids=[f"{a}-{p}-{'multires' if o else 'plain'}" for a, p, o in CASES])
def test_same_result_cold_and_warm(rooms_mission, alg, profile, overrides, ceiling):
    grid, poses = rooms_mission
    runs = []
    for k in range(3):
        if k == 0:
            clear_cache()
        ev = evaluate_mission(grid, poses, alg, np.random.default_rng(11), node_ceiling=ceiling,
                              profile=profile, overrides=overrides)
        runs.append(ev)
        if k == 1:  # dirty the process state with another mission in between
            evaluate_mission(grid, poses[::-1], alg, np.random.default_rng(5),
                             node_ceiling=ceiling, profile=profile, overrides=overrides)
    cold, warm, again = (_outcome(ev) for ev in runs)
    assert cold == warm == again
    assert runs[0].prep_cold_s > 0  # the first run after clear_cache built the preparation
    assert runs[1].prep_cold_s == runs[0].prep_cold_s  # recorded, not rebuilt
    assert _pools_clean()


def test_warm_mira_runs_deliver_paths(rooms_mission):
    """The cold/warm comparison above is not vacuous: MIRA-PRM and PRM solve this mission."""
    grid, poses = rooms_mission
    assert evaluate_mission(grid, poses, "mira-prm", np.random.default_rng(11),
                            node_ceiling=60).validated
    assert evaluate_mission(grid, poses, "prm", np.random.default_rng(11),
                            node_ceiling=120).validated


# ------------------------------------------------------- 3. sample_uniform == the old method


def _old_sample_uniform(grid, reserved, count, rng):
    if count <= 0:
        return np.empty((0, 2), dtype=np.int64)
    mask = grid.free.copy()
    mask[reserved[:, 0], reserved[:, 1]] = False
    flat = np.flatnonzero(mask)
    count = min(count, len(flat))
    pick = flat[rng.choice(len(flat), size=count, replace=False)]
    return np.column_stack(np.unravel_index(pick, grid.shape)).astype(np.int64)


@settings(max_examples=150, deadline=None)
@given(grids, st.data())
def test_sample_uniform_draws_the_same_cells_as_the_explicit_list(grid, data):
    h, w = grid.shape
    cell = st.tuples(st.integers(0, h - 1), st.integers(0, w - 1))
    base = data.draw(st.lists(cell, max_size=8))
    repeats = data.draw(st.lists(st.sampled_from(base), max_size=4)) if base else []
    reserved = np.array(base + repeats, dtype=np.int64).reshape(-1, 2)
    count = data.draw(st.one_of(st.integers(-2, 12), st.integers(0, h * w + 3)))
    seed = data.draw(st.integers(0, 2**32 - 1))
    rng_new, rng_old = np.random.default_rng(seed), np.random.default_rng(seed)
    got = sample_uniform(grid, reserved, count, rng_new)
    expect = _old_sample_uniform(grid, reserved, count, rng_old)
    assert got.dtype == np.int64 and got.shape == expect.shape
    assert np.array_equal(got, expect)
    # the generator advanced identically: the rest of a mission's stream is unchanged
    assert rng_new.bit_generator.state == rng_old.bit_generator.state
    assert not any(tuple(c) in set(map(tuple, reserved.tolist())) for c in got.tolist())


def test_sample_uniform_on_a_generated_map_with_blocked_and_repeated_reserved():
    grid = generate_map("bottleneck", 0).grid
    poses = generate_mission(grid, "random", 8, 3).poses
    blocked = np.argwhere(~grid.free)[:5]
    reserved = np.vstack([poses, poses[:3], blocked, blocked[:2]])
    for seed in range(5):
        for count in (1, 60, 420, grid.free_count):
            got = sample_uniform(grid, reserved, count, np.random.default_rng(seed))
            expect = _old_sample_uniform(grid, reserved, count, np.random.default_rng(seed))
            assert np.array_equal(got, expect), (seed, count)


# ------------------------------------------------- 4. a changed map invalidates the cache


def test_a_changed_map_gets_its_own_structures():
    grid = generate_map("rooms", 3).grid
    mm = mira_map(grid)
    d2_before = mm.d2.copy()
    rng = np.random.default_rng(0)
    free_cells = np.argwhere(grid.free)
    cells = free_cells[rng.choice(len(free_cells), size=25, replace=False)]
    closed = grid.with_blocked(cells)
    assert closed.digest() != grid.digest()
    mc = mira_map(closed)
    assert mc is not mm
    assert np.all(mc.d2[cells[:, 0], cells[:, 1]] == 0)
    assert np.array_equal(mc.d2, fields.edt_sq(closed.free))
    assert _same_partition(mc.labels, closed.components[0])
    # the first map's entry is untouched: same object, same values
    assert mira_map(grid) is mm
    assert np.array_equal(mm.d2, d2_before)
    assert np.all(mm.d2[cells[:, 0], cells[:, 1]] > 0)
    # a cache-free copy of a map (what the evaluation plans on) shares its preparation
    assert mira_map(fresh_grid(grid)) is mm
    assert free_index(fresh_grid(closed)) is free_index(closed)
    assert not np.array_equal(free_index(closed), free_index(grid))


def test_prep_timing_builds_once_then_reads_the_cache(monkeypatch):
    clear_cache()
    calls = {"map": 0, "gmax": 0}
    real_build, real_gmax = mapprep.build_mira_map, mapprep.g_raw_max

    def counting_build(g):
        calls["map"] += 1
        return real_build(g)

    def counting_gmax(*args):
        calls["gmax"] += 1
        return real_gmax(*args)

    monkeypatch.setattr(mapprep, "build_mira_map", counting_build)
    monkeypatch.setattr(mapprep, "g_raw_max", counting_gmax)
    grid = generate_map("cross-zone", 5).grid
    planner = get_spec("mira-prm").factory(None, None)
    first = prep_timing(planner, grid)
    assert isinstance(first, PrepTiming)
    assert first.cold_s > 0 and first.warm_s > 0
    assert calls == {"map": 1, "gmax": 1}
    mm = mira_map(grid)
    second = prep_timing(planner, grid)
    assert calls == {"map": 1, "gmax": 1}  # nothing rebuilt
    assert second.cold_s == first.cold_s  # the recorded build time of the same entries
    assert mira_map(grid) is mm

    def boom(_):
        raise AssertionError("a cached structure was rebuilt")

    assert prepared(grid, MIRA_MAP, boom) is mm
    # another planner's preparation of the same map is its own entry
    prm = get_spec("prm").factory(None, None)
    p1 = prep_timing(prm, grid)
    assert p1.cold_s > 0
    flat = free_index(grid)
    assert prepared(grid, FREE_INDEX, boom) is flat
    assert prep_timing(prm, grid).cold_s == p1.cold_s
    # the evaluation's untimed preparation reads the same cache (on its cache-free copy)
    call = planning_call(grid, "mira-prm")
    assert call.prepare().cold_s == first.cold_s
    assert calls == {"map": 1, "gmax": 1}
    # a planner without a preparation hook reports nothing
    assert prep_timing(object(), grid) == PrepTiming(0.0, 0.0)


def test_clear_cache_makes_the_next_use_cold(monkeypatch):
    grid = generate_map("maze", 2).grid
    mm = mira_map(grid)
    clear_cache()
    built = []
    real = mapprep.build_mira_map
    monkeypatch.setattr(mapprep, "build_mira_map", lambda g: built.append(1) or real(g))
    again = mira_map(grid)
    assert built == [1] and again is not mm
    assert np.array_equal(again.d2, mm.d2)


# ----------------------------------------------------- 5. closures keep the cache correct


@pytest.fixture(scope="module")
def gate():
    gm = generate_map("gate-closure", 0)
    poses = generate_mission(gm.grid, "cross-zone", 8, 1, keep_out=gm.keep_out).poses
    return gm, poses


CLOSURE_PROFILES = tuple(p for p in ("default", "full-rebuild") if p in MIRA_PROFILES)


@pytest.mark.parametrize("name", ["gate-lower", "pcs-aisle"])
@pytest.mark.parametrize("profile", CLOSURE_PROFILES)
@pytest.mark.parametrize("multires", [False, True])
def test_closures_leave_the_cached_map_intact(gate, name, profile, multires):
    gm, poses = gate
    grid = gm.grid
    clear_cache()
    mm = mira_map(grid)
    d2_before = mm.d2.copy()
    labels_before = mm.labels.copy()
    levels_before = [lv.free.copy() for lv in mm.levels]
    cells = gm.closures[name]
    updates = [MapUpdate(4, cells, name)]
    overrides = {"multires": True} if multires else None
    evs = [evaluate_mission(grid, poses, "mira-prm", _rng(name, profile), profile=profile,
                            updates=updates, overrides=overrides, node_ceiling=120)
           for _ in range(2)]
    ev = evs[0]
    assert _outcome(evs[0]) == _outcome(evs[1])  # warm run after a closure: same result
    assert ev.result.events and ev.result.events[0]["leg"] == 4
    # the cached structures of the original map are unchanged and still exact
    assert mira_map(grid) is mm
    assert np.array_equal(mm.d2, d2_before)
    assert np.array_equal(mm.d2, fields.edt_sq(grid.free))
    assert np.array_equal(mm.labels, labels_before)
    assert all(np.array_equal(lv.free, b) for lv, b in zip(mm.levels, levels_before,
                                                           strict=True))
    # the closed map's own structures are exact too
    closed = grid.with_blocked(cells)
    assert np.array_equal(mira_map(closed).d2, fields.edt_sq(closed.free))
    # delivered legs validate on the map they were planned on
    if ev.result.success:
        assert ev.validation.valid, ev.validation
        later = validate_mission(closed, poses[4:], [leg.waypoints for leg in ev.result.legs[4:]])
        assert later.valid, later
    assert _pools_clean()


# --------------------------------------------------------------------------- 6. pools


def test_pools_are_clean_after_several_missions():
    clear_cache()
    grid = generate_map("bottleneck", 1).grid
    algs = [("mira-prm", p) for p in MIRA_PROFILES] + [("prm", None), ("prm-star", None),
                                                      ("prm-rebuild", None)]
    for mi in range(3):
        poses = generate_mission(grid, "random", 6, mi).poses
        for alg, profile in algs:
            evaluate_mission(grid, poses, alg, _rng(alg, profile, mi), node_ceiling=60,
                             profile=profile)
            assert _pools_clean(), (alg, profile, mi)
    key = ("node_at", grid.shape, np.int32, -1)
    assert key in prep._pools  # the roadmaps did borrow from the pool
    assert prep._pools[key].is_clean()


@pytest.mark.parametrize(("alg", "profile", "closure"),
                         [("mira-prm", p, False) for p in MIRA_PROFILES]
                         + [("mira-prm", "full-rebuild", True), ("prm", None, False),
                            ("prm-star", None, False), ("prm-rebuild", None, False)])
def test_missions_give_back_every_borrowed_array(monkeypatch, gate, alg, profile, closure):
    """No pooled array is still on loan when a mission returns (so the next one reuses it)."""
    gm, poses = gate
    out = {}
    borrow, give_back = GridPool.borrow, GridPool.give_back

    def tracked_borrow(self):
        arr = borrow(self)
        out[id(arr)] = (self.shape, self.dtype.str, self.fill)
        return arr

    def tracked_give_back(self, arr):
        out.pop(id(arr), None)
        give_back(self, arr)

    monkeypatch.setattr(GridPool, "borrow", tracked_borrow)
    monkeypatch.setattr(GridPool, "give_back", tracked_give_back)
    updates = [MapUpdate(4, gm.closures["gate-lower"], "gate-lower")] if closure else []
    evaluate_mission(gm.grid, poses, alg, _rng("loan", alg, profile), profile=profile,
                     updates=updates, node_ceiling=120)
    assert out == {}
    assert _pools_clean()


def test_grid_pool_lends_arrays_in_their_fill_state():
    pool = GridPool((5, 7), np.int64, -1)
    a, b = pool.borrow(), pool.borrow()
    assert a is not b and a.shape == (5, 7) and a.dtype == np.int64
    assert np.all(a == -1) and np.all(b == -1)
    a[1, 2] = 4
    a[1, 2] = -1
    pool.give_back(a)
    assert pool.is_clean()
    again = pool.borrow()
    assert again is a and np.all(again == -1)
    again[0, 0] = 3  # a careless borrower: the check notices
    pool.give_back(again)
    assert not pool.is_clean()
    zero = GridPool((3,), np.float64, 0.0).borrow()
    assert np.all(zero == 0.0)
    assert grid_pool((4, 4), "t-pool", np.bool_, False) is grid_pool((4, 4), "t-pool",
                                                                      np.bool_, False)
    assert grid_pool((4, 4), "t-pool", np.bool_, False) is not grid_pool((4, 5), "t-pool",
                                                                          np.bool_, False)
    clear_cache()  # forget the test pool


# ------------------------------------------------------------------ 7. multires_guide


def _two_rooms() -> OccupancyGrid:
    """40 x 48 with a full-height wall at column 21: two free components."""
    free = np.ones((40, 48), dtype=bool)
    free[:, 21] = False
    free[10:14, 5:12] = False
    free[25:30, 30:40] = False
    return OccupancyGrid(free)


def test_multires_guide_feasible_and_infeasible_legs(monkeypatch):
    grid = _two_rooms()
    mm = build_mira_map(grid)
    top = max(lv.factor for lv in mm.levels)
    for s, t in [((2, 2), (37, 19)), ((20, 0), (5, 15)), ((1, 25), (38, 47))]:
        g = multires_guide(grid, mm.d2, mm.levels, mm.labels, s, t, top)
        assert g.feasible
        assert tuple(g.polyline[0]) == s and tuple(g.polyline[-1]) == t
        assert np.isfinite(g.length)

    def no_fine_search(*_a, **_k):
        raise AssertionError("fine A* ran for a leg the components already decide")

    monkeypatch.setattr(guides_mod, "astar", no_fine_search)
    # far apart, and across the wall from adjacent coarse blocks (a coarse chain exists there)
    for s, t in [((5, 5), (30, 45)), ((5, 20), (5, 22)), ((0, 19), (39, 23))]:
        for tp in sorted({lv.factor for lv in mm.levels}):
            g = multires_guide(grid, mm.d2, mm.levels, mm.labels, s, t, tp)
            assert not g.feasible and len(g.polyline) == 0, (s, t, tp)
            assert g.length == np.inf


def test_multires_guide_with_top_2_is_the_fixed_factor_guide():
    grid = _two_rooms()
    mm = build_mira_map(grid)
    rng = np.random.default_rng(7)
    free_cells = np.argwhere(grid.free)
    for _ in range(40):
        s, t = (tuple(int(x) for x in free_cells[i]) for i in rng.choice(len(free_cells), 2))
        a = multires_guide(grid, mm.d2, mm.levels, mm.labels, s, t, 2)
        b = leg_guide(grid, s, t, 2)
        assert np.array_equal(a.polyline, b.polyline), (s, t)
        assert a.feasible == b.feasible and a.coarse == b.coarse


@settings(max_examples=60, deadline=None)
@given(grids, st.data())
def test_multires_guide_properties_on_random_grids(grid, data):
    free_cells = np.argwhere(grid.free)
    if len(free_cells) < 2:
        return
    i = data.draw(st.integers(0, len(free_cells) - 1))
    j = data.draw(st.integers(0, len(free_cells) - 1))
    s, t = tuple(int(x) for x in free_cells[i]), tuple(int(x) for x in free_cells[j])
    mm = build_mira_map(grid)
    labels = grid.components[0]
    connected = labels[s] == labels[t]
    b = leg_guide(grid, s, t, 2)
    a = multires_guide(grid, mm.d2, mm.levels, mm.labels, s, t, 2)
    assert np.array_equal(a.polyline, b.polyline)
    for top in sorted({lv.factor for lv in mm.levels} | {2**10}):
        g = multires_guide(grid, mm.d2, mm.levels, mm.labels, s, t, top)
        assert g.feasible == connected, (s, t, top)
        if g.feasible:
            assert tuple(g.polyline[0]) == s and tuple(g.polyline[-1]) == t
            assert g.factor <= max(top, 2)
        # without the fine components (after a map change) fine A* decides: same guide
        g_none = multires_guide(grid, mm.d2, mm.levels, None, s, t, top)
        assert np.array_equal(g_none.polyline, g.polyline)


def test_top_factor_picks_the_coarsest_level_within_h_over_ratio():
    mm = mira_map(generate_map("rooms", 4).grid)
    assert [lv.factor for lv in mm.levels] == [2, 4, 8]
    assert top_factor(mm.levels, 1.0, 4.0) == 2
    assert top_factor(mm.levels, 16.0, 4.0) == 4
    assert top_factor(mm.levels, 33.0, 4.0) == 8
    assert top_factor(mm.levels, 1e6, 4.0) == 8
