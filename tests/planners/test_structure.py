"""LE-HG-PRM structure extraction: ridge thinning, doors, junctions, NMS and the cap."""

import numpy as np
import pytest

from mira.grid.occupancy import OccupancyGrid
from mira.planners.graph.structure import (
    Structure,
    StructureParams,
    cap_structure,
    extract_structure,
    greedy_nms,
    ridge_mask,
    skeleton_degree,
    thin,
)


def two_rooms(gap: int = 3) -> tuple[OccupancyGrid, slice]:
    """Two 28x19 rooms split by a 2-thick wall with one door gap of `gap` rows."""
    free = np.ones((30, 41), dtype=bool)
    free[[0, -1], :] = False
    free[:, [0, -1]] = False
    free[:, 19:21] = False
    rows = slice(14 - gap // 2, 14 - gap // 2 + gap)
    free[rows, 19:21] = True
    return OccupancyGrid(free), rows


def crossing() -> OccupancyGrid:
    """A plus-shaped pair of 5-wide corridors crossing at (20, 20)."""
    free = np.zeros((41, 41), dtype=bool)
    free[18:23, :] = True
    free[:, 18:23] = True
    return OccupancyGrid(free)


def sequential_nms(cells: np.ndarray, rank: np.ndarray, spacing: float) -> list[int]:
    kept: list[int] = []
    for i in np.argsort(rank, kind="stable"):
        if all(np.hypot(*(cells[i] - cells[j])) >= spacing for j in kept):
            kept.append(int(i))
    return kept


@pytest.mark.parametrize("gap", [3, 4])
def test_door_found_in_the_door_gap_of_two_rooms(gap):
    grid, rows = two_rooms(gap)
    st = extract_structure(grid)
    assert len(st.doors) >= 1
    in_gap = [(rows.start <= r < rows.stop) and 17 <= c <= 22 for r, c in st.doors.tolist()]
    assert any(in_gap)
    assert all(grid.clearance[r, c] <= 2.5 for r, c in st.doors.tolist())
    assert st.counts["n_doors"] == len(st.doors)


def test_wide_opening_is_not_a_door():
    grid, _ = two_rooms(7)
    st = extract_structure(grid)
    assert not any(17 <= c <= 22 for _, c in st.doors.tolist())


def test_junction_at_a_corridor_crossing():
    grid = crossing()
    st = extract_structure(grid)
    assert len(st.junctions) >= 1
    d = np.abs(st.junctions - 20).max(axis=1)
    assert d.min() <= 2
    assert len(st.doors) == 0  # 5-wide corridors have C = 3 on the centre line
    # aisles sampled along the arms, at least s_sk apart
    assert len(st.aisles) >= 8
    gaps = np.hypot(*(st.aisles[:, None, :] - st.aisles[None, :, :]).transpose(2, 0, 1))
    assert gaps[~np.eye(len(st.aisles), dtype=bool)].min() >= 6.0


def test_ridge_is_thinned_to_one_cell_across_a_corridor():
    free = np.zeros((20, 60), dtype=bool)
    free[5:11, :] = True  # 6 wide: the centre two rows have equal clearance
    grid = OccupancyGrid(free)
    sk = thin(ridge_mask(grid.clearance, grid.free))
    per_col = sk[:, 10:50].sum(axis=0)
    assert np.all(per_col == 1)
    degree, cross = skeleton_degree(sk)
    assert np.all(degree[sk][5:-5] <= 2) and np.all(cross[sk] <= 2)


def test_ridge_needs_clearance():
    free = np.zeros((10, 30), dtype=bool)
    free[4:6, :] = True  # 2 wide: clearance 1 everywhere
    grid = OccupancyGrid(free)
    assert not ridge_mask(grid.clearance, grid.free).any()


@pytest.mark.parametrize("seed", range(5))
def test_parallel_nms_equals_sequential_greedy(seed):
    rng = np.random.default_rng(seed)
    cells = np.unique(rng.integers(0, 40, size=(150, 2)), axis=0)
    rank = rng.integers(0, 6, size=len(cells)).astype(float)  # many ties
    spacing = float(rng.choice([3.0, 4.0, 6.0]))
    kept = greedy_nms(cells, rank, spacing)
    assert kept.tolist() == sequential_nms(cells, rank, spacing)


def test_nms_on_a_plateau_line_keeps_exact_spacing():
    cells = np.column_stack([np.zeros(40, dtype=int), np.arange(40)])
    kept = greedy_nms(cells, np.zeros(40), 6.0)
    assert cells[kept, 1].tolist() == list(range(0, 40, 6))


def test_cap_keeps_all_doors_first_then_junctions_then_nearest_aisles():
    doors = np.array([[1, 1], [1, 5], [1, 9]])
    junctions = np.array([[5, 5], [6, 6]])
    aisles = np.array([[9, 1], [9, 5], [9, 9]])
    st = Structure(np.zeros((10, 10), dtype=bool), doors, junctions, aisles)
    e = (np.zeros(3), np.array([0.5, 0.1]), np.array([0.9, 0.2, 0.4]))
    cells, kinds = cap_structure(st, e, cap=2)
    assert cells.tolist() == doors.tolist() and kinds.tolist() == [0, 0, 0]
    cells, kinds = cap_structure(st, e, cap=6)
    assert cells.tolist() == [[1, 1], [1, 5], [1, 9], [6, 6], [5, 5], [9, 5]]
    assert kinds.tolist() == [0, 0, 0, 1, 1, 2]


def test_all_doors_kept_in_a_leg_of_le_hg_prm():
    from mira.planners.hg_graph import LegContext
    from mira.planners.le_hg_prm import LEHGPRMParams, structure_seeds

    free = np.ones((30, 61), dtype=bool)
    for c in (15, 30, 45):
        free[:, c:c + 2] = False
        free[13:16, c:c + 2] = True
    grid = OccupancyGrid(free)
    ctx = LegContext.build(grid, (2, 2), (27, 58), 2.0)
    params = LEHGPRMParams(n_le=4)  # cap: 2 structure nodes, fewer than the doors
    seeds = structure_seeds(ctx, params)
    n_doors = seeds.diagnostics["n_doors"]
    assert n_doors >= 3
    assert seeds.diagnostics["struct_doors"] == n_doors == len(seeds.cells)
    assert seeds.n_fill == 0
    assert StructureParams().door_spacing == 3.0
