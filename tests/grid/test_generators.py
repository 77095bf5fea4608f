"""Topology families `maze`, `rooms`, `random`: determinism, connectivity, design properties."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from mira.grid.families import generate_map
from mira.grid.generators import DOOR_CORNER, _wall_starts

TOPOLOGY = ["maze", "rooms", "random"]


def _runs(line: np.ndarray) -> list[int]:
    """Lengths of the runs of True in a 1D boolean array."""
    labels, n = ndimage.label(line)
    return [int((labels == k).sum()) for k in range(1, n + 1)]


@pytest.mark.parametrize("family", TOPOLOGY)
def test_same_arguments_give_identical_bytes(family: str) -> None:
    a, b = generate_map(family, 7), generate_map(family, 7)
    assert a.grid.free.tobytes() == b.grid.free.tobytes()
    assert a.grid.digest() == b.grid.digest()


@pytest.mark.parametrize("family", TOPOLOGY)
def test_different_seeds_give_different_grids(family: str) -> None:
    digests = {generate_map(family, s).grid.digest() for s in range(4)}
    assert len(digests) == 4


@pytest.mark.parametrize(
    ("family", "size"),
    [("maze", (96, 128)), ("maze", (64, 80)), ("maze", (70, 90)),
     ("rooms", (96, 128)), ("rooms", (70, 90)),
     ("random", (96, 128)), ("random", (64, 80))],
)
def test_single_four_connected_component(family: str, size: tuple[int, int]) -> None:
    for seed in range(4):
        m = generate_map(family, seed, *size)
        assert m.grid.shape == size
        assert m.grid.n_components == 1


@pytest.mark.parametrize(
    ("family", "lo", "hi"), [("maze", 0.30, 0.45), ("rooms", 0.72, 0.84), ("random", 0.76, 0.81)]
)
def test_free_fraction_in_design_range(family: str, lo: float, hi: float) -> None:
    for seed in range(5):
        assert lo <= generate_map(family, seed).grid.free_fraction <= hi


def test_maze_is_a_perfect_maze_of_6x8_cells() -> None:
    # 48 corridor squares of 6x6 plus 47 spanning-tree passages of 6x10.
    m = generate_map("maze", 3)
    assert m.grid.free_count == 48 * 36 + 47 * 60
    centres = m.grid.free[8::16, 8::16]
    assert centres.shape == (6, 8) and centres.all()


def test_maze_border_and_leftover_cells_are_wall() -> None:
    free = generate_map("maze", 1, 70, 90).grid.free  # 4x5 macro cells, leftover 6 rows 10 cols
    assert not free[64:, :].any() and not free[:, 80:].any()
    assert not free[:5, :].any() and not free[:, :5].any()


def test_maze_corridor_width_override() -> None:
    base, narrow = generate_map("maze", 3), generate_map("maze", 3, corridor_width=4)
    assert base.grid.digest() != narrow.grid.digest()
    assert narrow.grid.free_count == 48 * 16 + 47 * 4 * 12
    assert narrow.params["corridor_width"] == 4
    assert narrow.grid.clearance.max() < base.grid.clearance.max()


def test_rooms_outer_walls_are_blocked() -> None:
    free = generate_map("rooms", 2).grid.free
    assert not free[:2].any() and not free[-2:].any()
    assert not free[:, :2].any() and not free[:, -2:].any()


def _room_layout(h: int, w: int) -> tuple[list[int], list[int]]:
    """Wall starts of the default 3x4 rooms."""
    return _wall_starts(h, 3, 2), _wall_starts(w, 4, 2)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rooms_every_shared_wall_has_one_or_two_doors_of_width_4_to_6(seed: int) -> None:
    free = generate_map("rooms", seed).grid.free
    rs, cs = _room_layout(96, 128)
    for i in range(3):
        for j in range(4):
            rows, cols = slice(rs[i] + 2, rs[i + 1]), slice(cs[j] + 2, cs[j + 1])
            walls = []
            if j < 3:
                walls.append(free[rows, cs[j + 1]:cs[j + 1] + 2].all(axis=1))
            if i < 2:
                walls.append(free[rs[i + 1]:rs[i + 1] + 2, cols].all(axis=0))
            for line in walls:
                runs = _runs(line)
                assert 0 < len(runs) <= 2 and all(4 <= r <= 6 for r in runs)
                assert not line[:DOOR_CORNER].any() and not line[-DOOR_CORNER:].any()


def test_rooms_furniture_keeps_clear_of_doors() -> None:
    for seed in range(4):
        free = generate_map("rooms", seed).grid.free
        rs, cs = _room_layout(96, 128)
        interior = np.zeros_like(free)
        for a, b in zip(rs, rs[1:], strict=False):
            for c0, c1 in zip(cs, cs[1:], strict=False):
                interior[a + 2:b, c0 + 2:c1] = True
        doors = free & ~interior
        near = ndimage.binary_dilation(doors, np.ones((7, 7), dtype=bool)) & interior
        assert free[near].all()


def test_random_reaches_density_and_override_takes_effect() -> None:
    dense, sparse = generate_map("random", 4), generate_map("random", 4, density=0.1)
    assert dense.grid.free_fraction <= 0.80 + 1e-9
    assert 0.86 <= sparse.grid.free_fraction <= 0.90 + 1e-9
    assert sparse.params["density"] == 0.1


def test_random_keeps_only_the_largest_component() -> None:
    m = generate_map("random", 11, density=0.45, side_min=2, side_max=6)
    assert m.grid.n_components == 1
    assert m.grid.free_fraction < 0.55
