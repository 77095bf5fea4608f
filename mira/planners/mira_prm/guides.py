"""Conservative coarse-grid guides between consecutive mission poses (MIRA-PRM spec section 2).

A guide is a prior / diagnostic reference only, never a delivered path: consecutive polyline
points may cut obstacle corners. Coarse cells are free only when all their fine cells are free;
each coarse cell on the coarse A* path maps to its free fine cell of largest clearance. When the
coarse grid has no path the guide falls back to fine-grid A*; when the fine grid has none either,
the leg is infeasible and the guide is empty.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mira.astar_grid import astar
from mira.geometry import dedupe_consecutive, polyline_length, supercover_cells
from mira.grid.occupancy import OccupancyGrid

_EMPTY = np.empty((0, 2), dtype=np.int64)
_EMPTY.setflags(write=False)


@dataclass(frozen=True, eq=False)
class Guide:
    """One leg's guide polyline (s first, t last; empty when the leg is infeasible)."""

    polyline: np.ndarray
    length: float
    coarse: bool

    @property
    def feasible(self) -> bool:
        """True when the guide exists (the leg is connected on the fine grid)."""
        return len(self.polyline) > 0


@dataclass(frozen=True, eq=False)
class CoarseMap:
    """Per-grid coarse data shared by all legs: coarse free mask and each block's best fine cell."""

    factor: int
    free: np.ndarray
    best: np.ndarray  # (H', W', 2) int64: the free fine cell of largest clearance per block


def _blocks(arr: np.ndarray, factor: int, fill: float | bool) -> np.ndarray:
    """Pad `arr` with `fill` to a multiple of `factor` and view it as (H', W', factor**2) blocks."""
    h, w = arr.shape
    hc, wc = -(-h // factor), -(-w // factor)
    padded = np.full((hc * factor, wc * factor), fill, dtype=arr.dtype)
    padded[:h, :w] = arr
    blocks = padded.reshape(hc, factor, wc, factor).transpose(0, 2, 1, 3)
    return blocks.reshape(hc, wc, factor * factor)


def coarse_free(free: np.ndarray, factor: int = 2) -> np.ndarray:
    """Conservative coarse mask: free iff all its fine cells are free (off-map = blocked)."""
    if factor < 1:
        raise ValueError(f"coarse factor must be >= 1, got {factor}")
    return _blocks(np.asarray(free, dtype=bool), factor, False).all(axis=2)


def coarse_map(grid: OccupancyGrid, factor: int = 2) -> CoarseMap:
    """Precompute the coarse mask and each block's free fine cell of largest clearance (vectorised).

    Within a block, argmax returns the first maximum in block-local row-major order, which is the
    lowest global row-major index among the tied cells.
    """
    score = np.where(grid.free, grid.clearance, -1.0)
    local = _blocks(score, factor, -1.0).argmax(axis=2)
    hc, wc = local.shape
    rows = np.arange(hc)[:, None] * factor + local // factor
    cols = np.arange(wc)[None, :] * factor + local % factor
    best = np.stack([rows, cols], axis=-1).astype(np.int64)
    return CoarseMap(factor=factor, free=coarse_free(grid.free, factor), best=best)


def _make_guide(polyline: np.ndarray, coarse: bool) -> Guide:
    """Wrap a polyline (consecutive duplicates dropped) into a read-only Guide."""
    poly = dedupe_consecutive(polyline)
    poly.setflags(write=False)
    return Guide(polyline=poly, length=polyline_length(poly), coarse=coarse)


def _infeasible() -> Guide:
    """The empty guide of a leg with no fine-grid path."""
    return Guide(polyline=_EMPTY, length=math.inf, coarse=False)


def _coarse_polyline(cmap: CoarseMap, s: tuple[int, int], t: tuple[int, int]) -> np.ndarray | None:
    """Coarse A* (s and t blocks forced free) mapped to fine cells, s prepended, t appended."""
    f = cmap.factor
    cs, ct = (s[0] // f, s[1] // f), (t[0] // f, t[1] // f)
    cfree = cmap.free.copy()
    cfree[cs] = True
    cfree[ct] = True
    path = astar(cfree, cs, ct)
    if not path.found:
        return None
    mid = cmap.best[path.cells[:, 0], path.cells[:, 1]]
    return np.vstack([np.array([s], dtype=np.int64), mid, np.array([t], dtype=np.int64)])


def leg_guide(
    grid: OccupancyGrid,
    s: Sequence[int] | np.ndarray,
    t: Sequence[int] | np.ndarray,
    factor: int = 2,
    cmap: CoarseMap | None = None,
) -> Guide:
    """Guide for the leg s -> t: coarse A* guide, else fine A* cells, else infeasible (empty).

    Disconnection is read off the grid's 4-connected components first (equivalent to 8-connected
    moves without corner cutting), so an infeasible leg costs no search. `cmap` (from
    `coarse_map(grid, factor)`) lets several legs of one grid share the coarse precomputation.
    """
    s = (int(s[0]), int(s[1]))
    t = (int(t[0]), int(t[1]))
    label_s, label_t = grid.component_of(*s), grid.component_of(*t)
    if label_s == 0 or label_s != label_t:
        return _infeasible()
    if s == t:
        return _make_guide(np.array([s], dtype=np.int64), coarse=True)
    if cmap is None or cmap.factor != factor:
        cmap = coarse_map(grid, factor)
    poly = _coarse_polyline(cmap, s, t)
    if poly is not None:
        return _make_guide(poly, coarse=True)
    fine = astar(grid.free, s, t)
    if not fine.found:
        return _infeasible()
    return _make_guide(fine.cells, coarse=False)


def mission_guides(grid: OccupancyGrid, poses: np.ndarray, factor: int = 2) -> list[Guide]:
    """One guide per leg (poses[j], poses[j+1]), sharing one coarse precomputation."""
    poses = np.asarray(poses, dtype=np.int64).reshape(-1, 2)
    cmap = coarse_map(grid, factor)
    return [leg_guide(grid, poses[j], poses[j + 1], factor, cmap) for j in range(len(poses) - 1)]


def _arc_points(poly: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """Points (n, 2) float at the given arc-length positions along a polyline."""
    pts = poly.astype(np.float64)
    seg = np.sqrt((np.diff(pts, axis=0) ** 2).sum(axis=1))
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    return np.stack([np.interp(positions, cum, pts[:, 0]), np.interp(positions, cum, pts[:, 1])],
                    axis=1)


def guide_samples(guide: Guide, spacing: float) -> np.ndarray:
    """Guide samples u_k: arc-length resampling every `spacing`, endpoints excluded, as cells.

    A feasible guide shorter than `spacing` yields its arc-length midpoint as the single sample.
    """
    if not spacing > 0:
        raise ValueError(f"spacing must be > 0, got {spacing}")
    if not guide.feasible:
        return _EMPTY.copy()
    poly, total = guide.polyline, guide.length
    n = int(math.floor(total / spacing)) if total > 0 else 0
    positions = spacing * np.arange(1, n + 1, dtype=np.float64)
    positions = positions[positions < total - 1e-9]
    if len(positions) == 0:
        positions = np.array([0.5 * total])
    if len(poly) == 1:
        pts = np.repeat(poly.astype(np.float64), len(positions), axis=0)
    else:
        pts = _arc_points(poly, positions)
    return dedupe_consecutive(np.rint(pts).astype(np.int64))


def _small_segment_cells(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Supercover cells of many short segments a[k] -> b[k] at once: (cells (n, 2), segment ids).

    A cell of the segment's bounding box meets the segment iff its closed square meets the
    line: 2 |dc (r - r0) - dr (c - c0)| <= |dr| + |dc| (the corners' cross products straddle 0).
    """
    lo, span = np.minimum(a, b), np.abs(b - a) + 1
    sizes = span[:, 0] * span[:, 1]
    seg = np.repeat(np.arange(len(a)), sizes)
    local = np.arange(int(sizes.sum())) - np.repeat(np.cumsum(sizes) - sizes, sizes)
    r = lo[seg, 0] + local // span[seg, 1]
    c = lo[seg, 1] + local % span[seg, 1]
    d = b - a
    cross = d[seg, 1] * (r - a[seg, 0]) - d[seg, 0] * (c - a[seg, 1])
    keep = 2 * np.abs(cross) <= np.abs(d[seg, 0]) + np.abs(d[seg, 1])
    return np.stack([r[keep], c[keep]], axis=1), seg[keep]


def _polylines_cells(
    polys: Sequence[np.ndarray], max_box: int = 64
) -> tuple[np.ndarray, np.ndarray]:
    """Supercover cells of several polylines in one batch: (cells (n, 2), polyline ids).

    Segments whose bounding box has at most `max_box` cells are rasterised vectorised; longer
    ones go through the exact supercover walk of the collision model. Duplicates remain.
    """
    starts = [p[:-1] if len(p) > 1 else p for p in polys]
    ends = [p[1:] if len(p) > 1 else p for p in polys]
    owner = np.repeat(np.arange(len(polys)), [len(x) for x in starts])
    if len(owner) == 0:
        return _EMPTY.copy(), np.empty(0, dtype=np.int64)
    a, b = np.concatenate(starts), np.concatenate(ends)
    small = (np.abs(b - a) + 1).prod(axis=1) <= max_box
    cells, seg = _small_segment_cells(a[small], b[small])
    cell_parts, id_parts = [cells], [owner[small][seg]]
    for k in np.flatnonzero(~small).tolist():
        walk = supercover_cells(int(a[k, 0]), int(a[k, 1]), int(b[k, 0]), int(b[k, 1]))
        cell_parts.append(walk)
        id_parts.append(np.full(len(walk), owner[k], dtype=np.int64))
    return np.concatenate(cell_parts), np.concatenate(id_parts)


def guide_cells(guide: Guide) -> np.ndarray:
    """Unique cells (k, 2), row-major sorted, of the polyline's supercover (for the flow field)."""
    if not guide.feasible:
        return _EMPTY.copy()
    cells, _ = _polylines_cells([guide.polyline])
    width = int(cells[:, 1].max()) + 1
    keys = np.unique(cells[:, 0] * width + cells[:, 1])
    return np.stack([keys // width, keys % width], axis=1).astype(np.int64)


def leg_counts(guides: Sequence[Guide], shape: tuple[int, int]) -> np.ndarray:
    """K(x): how many legs' guide cells (supercover, unique per leg) include x; one batch."""
    h, w = shape
    polys = [g.polyline for g in guides if g.feasible]
    cells, owner = _polylines_cells(polys)
    inside = (cells[:, 0] >= 0) & (cells[:, 0] < h) & (cells[:, 1] >= 0) & (cells[:, 1] < w)
    flat = cells[inside, 0] * w + cells[inside, 1]
    keys = np.unique(owner[inside] * (h * w) + flat)
    return np.bincount(keys % (h * w), minlength=h * w).reshape(h, w).astype(np.float64)
