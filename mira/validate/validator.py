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


def _in_bounds(cells: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    rows, cols = cells[:, 0], cells[:, 1]
    return (rows >= 0) & (rows < shape[0]) & (cols >= 0) & (cols < shape[1])


COORD_LIMIT = 2**31
"""Waypoint coordinates must be integers below this in magnitude (the records' int32)."""


def _as_leg(leg: object) -> np.ndarray | None:
    """The leg as (k, 2) int64, or None when it is not a list of finite integer pairs that
    fit the records' int32 coordinates (such a leg is an invalid path, never an error)."""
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
    n_segments = 0
    length = 0.0
    touched: list[np.ndarray] = []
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
        for a, b in zip(leg[:-1], leg[1:], strict=True):
            n_segments += 1
            length += float(np.hypot(*(b - a)))
            cells = segment_cells(a[0], a[1], b[0], b[1], box)
            touched.append(cells)
            inb = _in_bounds(cells, shape)
            ends_on_grid = _in_bounds(np.stack([a, b]), shape).all()
            if (not ends_on_grid or not inb.all()
                    or not grid.free[cells[inb, 0], cells[inb, 1]].all()):
                invalid_segments += 1
    if touched:
        allc = np.unique(np.concatenate(touched), axis=0)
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
