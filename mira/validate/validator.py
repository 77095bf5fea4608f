"""The independent validator: re-checks every delivered path with its own traversal code.

It shares no collision code with the planners (`mira.planners.geometry.collision`): where
they walk a segment crossing by crossing, this module sweeps it column by column. For column
c the segment's x-range is ``[max(c-.5, x0), min(c+.5, x1)]``; y is linear over it, so the
touched rows are those whose closed interval ``[r-.5, r+.5]`` meets the y-range. All
arithmetic is on integers (coordinates scaled by ``2|dc|``), so corner and edge contacts are
decided exactly.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from mira.grid.occupancy import OccupancyGrid


@dataclass(frozen=True)
class ValidationReport:
    """What the validator found for one mission's delivered legs."""

    valid: bool
    collision_cells: int
    out_of_bounds_cells: int
    invalid_segments: int
    goal_mismatches: int
    min_clearance: float | None
    path_length: float
    n_legs: int
    n_segments: int

    def to_dict(self) -> dict:
        """Plain-JSON view."""
        return asdict(self)


def segment_cells(r0: int, c0: int, r1: int, c1: int,
                  box: tuple[int, int, int, int] | None = None) -> np.ndarray:
    """Every cell (k, 2) whose closed square meets the segment between two cell centres.

    With `box` = (row_lo, row_hi, col_lo, col_hi) only the cells inside it are returned, in
    time and memory bounded by the box, however long the segment is.
    """
    r0, c0, r1, c1 = int(r0), int(c0), int(r1), int(c1)
    rlo, rhi, clo, chi = box if box is not None else (min(r0, r1), max(r0, r1),
                                                      min(c0, c1), max(c0, c1))
    if c0 == c1:
        if not clo <= c0 <= chi:
            return np.empty((0, 2), dtype=np.int64)
        rows = np.arange(max(min(r0, r1), rlo), min(max(r0, r1), rhi) + 1, dtype=np.int64)
        return np.column_stack([rows, np.full_like(rows, c0)])
    if c0 > c1:
        r0, c0, r1, c1 = r1, c1, r0, c0
    dc = c1 - c0  # > 0
    dr = r1 - r0
    cols = np.arange(max(c0, clo), min(c1, chi) + 1, dtype=np.int64)
    if max(abs(r0), abs(c0), abs(r1), abs(c1)) > 1 << 20:
        cols = cols.astype(object)  # exact Python integers: the products below exceed int64
    # x in doubled units: X = 2x; the column's share of the segment is [xa, xb].
    xa = np.maximum(2 * cols - 1, 2 * c0)
    xb = np.minimum(2 * cols + 1, 2 * c1)
    # y(X) * 2dc = 2 r0 dc + (X - 2 c0) dr  =: Y(X)  (Python ints: no overflow for any input)
    ya = 2 * r0 * dc + (xa - 2 * c0) * dr
    yb = 2 * r0 * dc + (xb - 2 * c0) * dr
    y_lo = np.minimum(ya, yb)
    y_hi = np.maximum(ya, yb)
    # r >= y_lo/(2dc) - 1/2  <=>  r >= ceil((y_lo - dc) / (2dc)); likewise the upper bound.
    den = 2 * dc
    r_lo = np.maximum(-((-(y_lo - dc)) // den), rlo).astype(np.int64)
    r_hi = np.minimum((y_hi + dc) // den, rhi).astype(np.int64)
    counts = np.maximum(r_hi - r_lo + 1, 0)
    cols = cols.astype(np.int64)
    col_rep = np.repeat(cols, counts)
    starts = np.repeat(r_lo, counts)
    offsets = np.arange(int(counts.sum()), dtype=np.int64) - np.repeat(
        np.cumsum(counts) - counts, counts
    )
    return np.column_stack([starts + offsets, col_rep]).astype(np.int64)


EXACT_INT64 = 1 << 20
"""Coordinates up to this magnitude keep the sweep's integer products inside int64."""


def _expand(starts: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(owner, value): for each i, counts[i] entries starts[i], starts[i] + 1, ..."""
    owner = np.repeat(np.arange(len(counts), dtype=np.int64), counts)
    offsets = np.arange(int(counts.sum()), dtype=np.int64) - np.repeat(
        np.cumsum(counts) - counts, counts)
    return owner, starts[owner] + offsets


def segments_cells(segments: np.ndarray, box: tuple[int, int, int, int]
                   ) -> tuple[np.ndarray, np.ndarray]:
    """`segment_cells` for many segments at once, (n, 4) rows r0, c0, r1, c1 with coordinates
    of magnitude at most EXACT_INT64: (cells (k, 2), owner (k,)), the segment of each cell.

    The same column sweep, vectorised over every column of every segment (one NumPy pass per
    mission instead of one per segment)."""
    seg = np.asarray(segments, dtype=np.int64).reshape(-1, 4)
    rlo, rhi, clo, chi = box
    swap = seg[:, 1] > seg[:, 3]
    r0 = np.where(swap, seg[:, 2], seg[:, 0])
    c0 = np.where(swap, seg[:, 3], seg[:, 1])
    r1 = np.where(swap, seg[:, 0], seg[:, 2])
    c1 = np.where(swap, seg[:, 1], seg[:, 3])
    lo = np.maximum(c0, clo)
    ncols = np.maximum(np.minimum(c1, chi) - lo + 1, 0)
    owner, cols = _expand(lo, ncols)
    r0, c0, r1, c1 = r0[owner], c0[owner], r1[owner], c1[owner]
    dc, dr = c1 - c0, r1 - r0
    vertical = dc == 0
    den = np.where(vertical, 1, 2 * dc)
    xa = np.maximum(2 * cols - 1, 2 * c0)
    xb = np.minimum(2 * cols + 1, 2 * c1)
    ya = 2 * r0 * dc + (xa - 2 * c0) * dr
    yb = 2 * r0 * dc + (xb - 2 * c0) * dr
    y_lo, y_hi = np.minimum(ya, yb), np.maximum(ya, yb)
    r_lo = np.where(vertical, np.minimum(r0, r1), -((-(y_lo - dc)) // den))
    r_hi = np.where(vertical, np.maximum(r0, r1), (y_hi + dc) // den)
    r_lo, r_hi = np.maximum(r_lo, rlo), np.minimum(r_hi, rhi)
    counts = np.maximum(r_hi - r_lo + 1, 0)
    which, rows = _expand(r_lo, counts)
    return np.column_stack([rows, cols[which]]), owner[which]


def _in_bounds(cells: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    rows, cols = cells[:, 0], cells[:, 1]
    return (rows >= 0) & (rows < shape[0]) & (cols >= 0) & (cols < shape[1])


COORD_LIMIT = 2**31
"""Waypoint coordinates must be integers below this in magnitude (the records' int32)."""


def _as_leg(leg: object) -> np.ndarray | None:
    """The leg as (k, 2) int64, or None when it is not a list of finite integer pairs that
    fit the records' int32 coordinates (such a leg is an invalid path, never an error)."""
    if isinstance(leg, np.ndarray) and leg.dtype.kind in "iu" and leg.ndim == 2 and \
            leg.shape[1] == 2 and (leg.size == 0 or int(np.abs(leg).max()) < COORD_LIMIT):
        return leg.astype(np.int64, copy=False)  # a planner's or a record's legs: no value loop
    try:
        arr = np.asarray(leg, dtype=object)
        if arr.size == 0:
            return np.empty((0, 2), dtype=np.int64)
        if arr.size % 2:
            return None
        values = arr.reshape(-1)
        for v in values:
            if isinstance(v, bool) or not isinstance(v, (int, np.integer, float, np.floating)):
                return None
            if not np.isfinite(v) or v != int(v) or abs(int(v)) >= COORD_LIMIT:
                return None
        return np.array([int(v) for v in values], dtype=np.int64).reshape(-1, 2)
    except (TypeError, ValueError, OverflowError):
        return None


def _mission_cells(seg: np.ndarray, box: tuple[int, int, int, int]
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Cells and owning segment of every segment (batched; per segment where coordinates are
    too large for exact int64 products)."""
    if int(np.abs(seg).max()) <= EXACT_INT64:
        return segments_cells(seg, box)
    parts = [segment_cells(*row, box) for row in seg.tolist()]
    owner = np.repeat(np.arange(len(parts), dtype=np.int64), [len(p) for p in parts])
    return np.concatenate(parts).astype(np.int64), owner


def _unique_cells(cells: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Distinct cells of the grid plus its one-cell ring, sorted by (row, col)."""
    width = shape[1] + 2
    code = np.unique((cells[:, 0] + 1) * width + (cells[:, 1] + 1))
    return np.column_stack([code // width - 1, code % width - 1]).astype(np.int64)


def validate_mission(
    grid: OccupancyGrid, poses: np.ndarray, legs: Sequence[object]
) -> ValidationReport:
    """Check delivered legs against the map and the ordered poses.

    Leg j must start exactly at ``poses[j]`` and end exactly at ``poses[j+1]``; a missing or
    empty leg is a goal mismatch. `collision_cells` and `out_of_bounds_cells` count distinct
    cells over the whole mission; `invalid_segments` counts segments touching any of them.
    `min_clearance` is the smallest clearance over the cells the path touches (0 when it
    touches an obstacle, None when there is no path at all).

    Work and memory are bounded by the grid, not by the coordinates: segments are traversed
    only inside the grid plus a one-cell ring, so `out_of_bounds_cells` counts the off-grid
    cells of that ring (a path leaving the map is invalid whatever the count). A leg that is
    not a list of finite integer pairs below 2**31 is an invalid segment.
    """
    poses = np.asarray(poses, dtype=np.int64).reshape(-1, 2)
    n_expected = len(poses) - 1
    shape = grid.shape
    mismatches = 0
    invalid_segments = 0
    touched: list[np.ndarray] = []
    segments: list[np.ndarray] = []
    legs = list(legs)
    box = (-1, shape[0], -1, shape[1])
    for j in range(max(n_expected, len(legs))):
        if j >= len(legs) or j >= n_expected:
            mismatches += 1
            continue
        leg = _as_leg(legs[j])
        if leg is None:
            mismatches += 1
            invalid_segments += 1
            continue
        if len(leg) == 0:
            mismatches += 1
            continue
        if not (np.array_equal(leg[0], poses[j]) and np.array_equal(leg[-1], poses[j + 1])):
            mismatches += 1
        if len(leg) == 1:
            if (-1 <= leg[0, 0] <= shape[0]) and (-1 <= leg[0, 1] <= shape[1]):
                touched.append(leg)
            if not _in_bounds(leg, shape).all() or not grid.free[tuple(leg[0])]:
                invalid_segments += 1
        segments.append(np.hstack([leg[:-1], leg[1:]]))
    seg = np.concatenate(segments) if segments else np.empty((0, 4), dtype=np.int64)
    n_segments = len(seg)
    lengths = np.hypot(seg[:, 2] - seg[:, 0], seg[:, 3] - seg[:, 1]).astype(float)
    length = float(np.cumsum(lengths)[-1]) if n_segments else 0.0  # summed in order
    if n_segments:
        cells, owner = _mission_cells(seg, box)
        touched.append(cells)
        inb = _in_bounds(cells, shape)
        bad = ~inb
        bad[inb] = ~grid.free[cells[inb, 0], cells[inb, 1]]
        bad_seg = np.bincount(owner, weights=bad, minlength=n_segments) > 0
        ends_on = _in_bounds(seg[:, :2], shape) & _in_bounds(seg[:, 2:], shape)
        invalid_segments += int((bad_seg | ~ends_on).sum())
    if touched:
        allc = _unique_cells(np.concatenate(touched), shape)
        inb = _in_bounds(allc, shape)
        oob = int((~inb).sum())
        inside = allc[inb]
        blocked = ~grid.free[inside[:, 0], inside[:, 1]]
        collisions = int(blocked.sum())
        if oob or collisions or invalid_segments or len(inside) == 0:
            min_clear: float | None = 0.0
        else:
            min_clear = float(grid.clearance[inside[:, 0], inside[:, 1]].min())
    else:
        oob = collisions = 0
        min_clear = None
    valid = (
        mismatches == 0
        and invalid_segments == 0
        and collisions == 0
        and oob == 0
        and n_expected >= 1
    )
    return ValidationReport(
        valid=bool(valid),
        collision_cells=collisions,
        out_of_bounds_cells=oob,
        invalid_segments=invalid_segments,
        goal_mismatches=mismatches,
        min_clearance=min_clear,
        path_length=length,
        n_legs=len(legs),
        n_segments=n_segments,
    )
