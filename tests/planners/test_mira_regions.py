"""MIRA-PRM's region graph (guides of the default profile) and the corridor marking kernels."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from mira.grid.occupancy import FOUR_CONNECTED, OccupancyGrid
from mira.planners.geometry.collision import segment_free
from mira.planners.mira_prm.fields import edt_sq, mark_near, mark_near_free
from mira.planners.mira_prm.guides import multires_guide
from mira.planners.mira_prm.mapprep import build_mira_map, build_regions
from mira.planners.mira_prm.regions import (
    build_region_graph,
    pull_taut,
    pulled_route,
    region_factor,
    region_route,
)


def _random_free(seed: int, h: int, w: int, density: float) -> np.ndarray:
    return np.random.default_rng(seed).random((h, w)) >= density


@settings(max_examples=40)
@given(seed=st.integers(0, 10_000), h=st.integers(1, 40), w=st.integers(1, 40),
       density=st.floats(0.0, 0.6), factor=st.sampled_from([2, 4, 8]))
def test_regions_join_exactly_the_cells_a_free_path_joins(seed, h, w, density, factor):
    """Two free cells have a region chain iff they share a 4-connected component, and the
    chain's guide runs in free space (every segment collision-free)."""
    free = _random_free(seed, h, w, density)
    rg = build_region_graph(free, edt_sq(free), factor)
    labels, _ = ndimage.label(free, structure=FOUR_CONNECTED)
    cells = np.argwhere(free)
    if len(cells) < 2:
        return
    rng = np.random.default_rng(seed)
    for _ in range(6):
        s, t = (tuple(int(v) for v in cells[i]) for i in rng.integers(0, len(cells), 2))
        route = region_route(rg, s, t)
        assert (len(route) > 0) == (labels[s] == labels[t])
        if len(route):
            assert tuple(route[0]) == s and tuple(route[-1]) == t
            steps = zip(route[:-1], route[1:], strict=True)
            assert all(segment_free(free, *a, *b) for a, b in steps)


@settings(max_examples=40)
@given(seed=st.integers(0, 10_000), h=st.integers(2, 40), w=st.integers(2, 40),
       density=st.floats(0.0, 0.5), factor=st.sampled_from([2, 4, 8]))
def test_pulled_route_keeps_the_ends_and_free_segments_with_fewer_vertices(seed, h, w, density,
                                                                           factor):
    """The taut guide is the route's own points in order, ends kept, every segment free, and
    never longer than the route it was pulled from."""
    free = _random_free(seed, h, w, density)
    rg = build_region_graph(free, edt_sq(free), factor)
    cells = np.argwhere(free)
    if len(cells) < 2:
        return
    rng = np.random.default_rng(seed)
    for _ in range(6):
        s, t = (tuple(int(v) for v in cells[i]) for i in rng.integers(0, len(cells), 2))
        route, taut = region_route(rg, s, t), pulled_route(rg, s, t)
        assert len(taut) == len(route) or 0 < len(taut) < len(route)
        if not len(route):
            continue
        assert tuple(taut[0]) == s and tuple(taut[-1]) == t
        index = {tuple(p): i for i, p in reversed(list(enumerate(route.tolist())))}
        positions = [index[tuple(p)] for p in taut.tolist()]
        assert positions == sorted(positions)
        assert all(segment_free(free, *a, *b) for a, b in zip(taut[:-1], taut[1:], strict=True))
        length = lambda p: float(np.hypot(*np.diff(p, axis=0).T).sum())  # noqa: E731
        assert length(taut) <= length(route) + 1e-9


def test_pull_taut_straightens_a_staircase_in_open_space():
    """Cells of a staircase in an empty room pull to their two ends."""
    free = np.ones((20, 20), dtype=bool)
    stairs = np.array([[i // 2 + i % 2, i // 2] for i in range(30)], dtype=np.int64)
    assert pull_taut(free, stairs).tolist() == [stairs[0].tolist(), stairs[-1].tolist()]


def test_regions_split_a_block_cut_by_a_wall():
    """A 4x4 block cut top to bottom by a wall holds two regions, joined through the block
    below it."""
    free = np.ones((8, 8), dtype=bool)
    free[0:4, 2] = False
    rg = build_region_graph(free, edt_sq(free), 4)
    left, right = rg.region[0, 0], rg.region[0, 3]
    assert left != right and left >= 0 and right >= 0
    assert rg.region[3, 2] == -1
    route = region_route(rg, (0, 0), (0, 3))
    assert len(route) == 2 + 2  # s, the portal into the block below, the portal out, t
    assert route[1, 0] in (3, 4) and route[1, 1] in (0, 1)  # on the seam left / below
    assert route[2, 0] in (3, 4) and route[2, 1] == 3  # on the seam below / right
    region = rg.region[free]
    assert region.min() >= 0 and len(np.unique(region)) == rg.size


def test_region_representative_is_the_cell_of_largest_clearance():
    free = np.ones((8, 8), dtype=bool)
    d2 = edt_sq(free)
    rg = build_region_graph(free, d2, 8)
    (r, c), = rg.rep
    assert d2[r, c] == d2.max()


def test_region_edges_are_symmetric_and_weigh_the_distance_between_representatives():
    free = _random_free(3, 30, 30, 0.3)
    rg = build_region_graph(free, edt_sq(free), 4)
    edges = set()
    for a in range(rg.size):
        for e in range(rg.indptr[a], rg.indptr[a + 1]):
            b = int(rg.indices[e])
            edges.add((a, b))
            assert np.isclose(rg.weights[e], np.hypot(*(rg.rep[a] - rg.rep[b])))
    assert all((b, a) in edges for a, b in edges)


def test_region_factor_gives_about_64_blocks_per_side():
    assert region_factor((256, 256)) == 4
    assert region_factor((512, 300)) == 8
    assert region_factor((4096, 4096)) == 64
    assert region_factor((20, 20)) == 2


def test_region_guide_of_an_unreachable_leg_is_infeasible():
    free = np.ones((16, 16), dtype=bool)
    free[:, 8] = False
    grid = OccupancyGrid(free)
    mm = build_mira_map(grid)
    guide = multires_guide(grid, mm.d2, mm.levels, mm.labels, (2, 2), (2, 12), 2,
                           build_regions(grid))
    assert not guide.feasible
    ok = multires_guide(grid, mm.d2, mm.levels, mm.labels, (2, 2), (12, 3), 2,
                        build_regions(grid))
    assert ok.feasible and ok.factor == region_factor(grid.shape)


def _brute_discs(shape, cells, radius):
    rr, cc = np.indices(shape)
    mask = np.zeros(shape, dtype=bool)
    if radius < 0:
        return mask
    for qr, qc in cells:
        mask |= (rr - qr) ** 2 + (cc - qc) ** 2 <= radius * radius
    return mask


@settings(max_examples=60)
@given(seed=st.integers(0, 10_000), h=st.integers(1, 30), w=st.integers(1, 30),
       n=st.integers(0, 6), radius=st.sampled_from([-1.0, 0.0, 0.5, 1.0, 1.5, 2.9, 3.0, 7.3,
                                                    40.0]))
def test_disc_marking_matches_the_direct_definition(seed, h, w, n, radius):
    """The row-run kernels mark exactly the cells within `radius` of a centre (centres may
    lie off the map) and count each free, untaken one once."""
    rng = np.random.default_rng(seed)
    cells = np.column_stack([rng.integers(-3, h + 3, n), rng.integers(-3, w + 3, n)])
    cells = cells.astype(np.int64).reshape(-1, 2)
    free = rng.random((h, w)) < 0.7
    taken = rng.random((h, w)) < 0.2
    expect = _brute_discs((h, w), cells, radius)
    got = np.zeros((h, w), dtype=bool)
    mark_near(got, cells, radius)
    assert (got == expect).all()
    got_free = np.zeros((h, w), dtype=bool)
    room = mark_near_free(got_free, free, taken, cells, radius)
    assert (got_free == (expect & free)).all()
    assert room == int((expect & free & ~taken).sum())
