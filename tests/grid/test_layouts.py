"""BESS development layouts: block patterns, wall openings, gate-closure events."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from mira.errors import InputError
from mira.grid.families import generate_map

LAYOUTS = ["regular", "cross-zone", "bottleneck", "gate-closure"]


def _runs(line: np.ndarray) -> list[tuple[int, int]]:
    """(start, length) of the runs of True in a 1D boolean array."""
    labels, n = ndimage.label(line)
    out = []
    for k in range(1, n + 1):
        idx = np.flatnonzero(labels == k)
        out.append((int(idx[0]), len(idx)))
    return out


def _wall_openings(free: np.ndarray) -> list[tuple[int, int]]:
    """Openings through the default 2-thick middle wall (columns 63 and 64 of 128)."""
    wall = free[:, 63:65]
    assert (wall[:, 0] == wall[:, 1]).all()
    return _runs(wall[:, 0])


def _blocks(free: np.ndarray, wall: tuple[int, int] | None) -> list[tuple[slice, slice]]:
    """Bounding boxes of the obstacle blocks, the wall pieces left out."""
    boxes = ndimage.find_objects(ndimage.label(~free)[0])
    if wall is None:
        return boxes
    return [b for b in boxes if b[1].stop <= wall[0] or b[1].start >= wall[1]]


def _min_gap(boxes: list[tuple[slice, slice]], others: list[tuple[slice, slice]]) -> int:
    """Smallest aisle between a block and any box facing it along a row or column."""
    gaps = []
    for a in boxes:
        for b in others:
            if a == b:
                continue
            rows_overlap = a[0].start < b[0].stop and b[0].start < a[0].stop
            cols_overlap = a[1].start < b[1].stop and b[1].start < a[1].stop
            if rows_overlap:
                gaps.append(max(b[1].start - a[1].stop, a[1].start - b[1].stop))
            elif cols_overlap:
                gaps.append(max(b[0].start - a[0].stop, a[0].start - b[0].stop))
    return min(gaps)


def _margin(boxes: list[tuple[slice, slice]], shape: tuple[int, int]) -> int:
    """Narrowest perimeter road between the blocks and the map border."""
    return min(min(b[0].start, b[1].start, shape[0] - b[0].stop, shape[1] - b[1].stop)
               for b in boxes)


@pytest.mark.parametrize("family", LAYOUTS)
def test_layout_connected_at_default_and_other_sizes(family: str) -> None:
    for size in [(96, 128), (80, 120), (120, 160)]:
        m = generate_map(family, 0, *size)
        assert m.grid.shape == size and m.grid.n_components == 1


@pytest.mark.parametrize("family", LAYOUTS)
def test_layouts_are_seed_independent(family: str) -> None:
    a, b = generate_map(family, 0), generate_map(family, 12345)
    assert a.grid.free.tobytes() == b.grid.free.tobytes()
    assert b.grid.name == f"{family}-s12345"


@pytest.mark.parametrize(
    ("family", "lo", "hi"),
    [("regular", 0.70, 0.75), ("cross-zone", 0.70, 0.78), ("bottleneck", 0.82, 0.88),
     ("gate-closure", 0.70, 0.78)],
)
def test_layout_free_fraction(family: str, lo: float, hi: float) -> None:
    assert lo <= generate_map(family, 0).grid.free_fraction <= hi


def test_regular_blocks_aisles_and_road() -> None:
    free = generate_map("regular", 0).grid.free
    boxes = _blocks(free, None)
    assert len(boxes) == 24
    assert all((b[0].stop - b[0].start, b[1].stop - b[1].start) == (10, 14) for b in boxes)
    assert _min_gap(boxes, boxes) >= 4
    assert _margin(boxes, free.shape) >= 6
    assert free[0].all() and free[-1].all() and free[:, 0].all() and free[:, -1].all()


def test_regular_block_override_and_too_small() -> None:
    m = generate_map("regular", 0, 64, 80, block_cols=4, block_w=12)
    assert len(_blocks(m.grid.free, None)) == 16 and m.grid.n_components == 1
    with pytest.raises(InputError, match="too small for family 'regular'"):
        generate_map("regular", 0, 64, 80)
    with pytest.raises(InputError, match="too small"):
        generate_map("regular", 0, aisle=12)


def test_cross_zone_crossings() -> None:
    free = generate_map("cross-zone", 0).grid.free
    openings = _wall_openings(free)
    assert [w for _, w in openings] == [5, 5, 5]
    boxes = _blocks(free, (63, 65))
    assert len(boxes) == 12 and _min_gap(boxes, boxes) >= 5 and _margin(boxes, free.shape) >= 6
    two = generate_map("cross-zone", 0, crossings=2, crossing_width=7).grid.free
    assert [w for _, w in _wall_openings(two)] == [7, 7]


def test_bottleneck_single_gap_and_wide_aisles() -> None:
    free = generate_map("bottleneck", 0).grid.free
    assert _wall_openings(free) == [(43, 10)]
    boxes = _blocks(free, (63, 65))
    walls = [b for b in ndimage.find_objects(ndimage.label(~free)[0]) if b not in boxes]
    assert len(boxes) == 8 and _min_gap(boxes, boxes + walls) >= 6
    assert _margin(boxes, free.shape) >= 6


@pytest.mark.parametrize("gap", [2, 6, 9])
def test_bottleneck_gap_width_override(gap: int) -> None:
    m = generate_map("bottleneck", 0, gap_width=gap)
    [(_, width)] = _wall_openings(m.grid.free)
    assert width == gap and m.params["gap_width"] == gap and m.grid.n_components == 1


def test_gate_closure_events() -> None:
    m = generate_map("gate-closure", 0)
    assert sorted(m.closures) == ["gate-lower", "gate-upper", "pcs-aisle"]
    sizes = {name: len(cells) for name, cells in m.closures.items()}
    assert sizes == {"gate-lower": 8, "gate-upper": 8, "pcs-aisle": 6}
    rows = {name: cells[:, 0].mean() for name, cells in m.closures.items()}
    assert rows["gate-upper"] < rows["pcs-aisle"] < rows["gate-lower"]
    assert [w for _, w in _wall_openings(m.grid.free)] == [4, 3, 4]
    for name, cells in m.closures.items():
        assert cells.dtype == np.int64 and cells.shape[1] == 2
        assert m.grid.free[cells[:, 0], cells[:, 1]].all()
        assert set(cells[:, 1].tolist()) == {63, 64}  # full wall thickness
        closed = m.grid.with_blocked(cells)
        assert closed.n_components == 1, name
    all_closed = m.grid.with_blocked(np.concatenate(list(m.closures.values())))
    assert all_closed.n_components == 2


def test_gate_closure_keep_out_is_closures_grown_by_two() -> None:
    m = generate_map("gate-closure", 0)
    expected = np.zeros(m.grid.shape, dtype=bool)
    for cells in m.closures.values():
        for r, c in cells:
            expected[r - 2:r + 3, c - 2:c + 3] = True
    assert (m.keep_out == expected).all()
    assert m.keep_out.dtype == bool and not m.keep_out.flags.writeable


def test_gate_closure_connected_when_closed_at_other_size() -> None:
    m = generate_map("gate-closure", 3, 80, 120)
    for cells in m.closures.values():
        assert m.grid.with_blocked(cells).n_components == 1
