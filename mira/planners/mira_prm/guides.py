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
from numba import njit

from mira.grid.occupancy import OccupancyGrid
from mira.planners.geometry.astar_grid import astar, astar_core
from mira.planners.geometry.collision import dedupe_consecutive, polyline_length
from mira.planners.mira_prm.fields import edt_sq
from mira.planners.mira_prm.flow import _leg_cells, leg_cells
from mira.planners.mira_prm.regions import RegionGraph, pulled_route
from mira.planners.prepared import grid_pool

_EMPTY = np.empty((0, 2), dtype=np.int64)
_EMPTY.setflags(write=False)


@dataclass(frozen=True, eq=False)
class Guide:
    """One leg's guide polyline (s first, t last; empty when the leg is infeasible)."""

    polyline: np.ndarray
    length: float
    coarse: bool
    factor: int = 2
    """Block size of the coarse level the guide was searched on (coarse guides)."""

    @property
    def feasible(self) -> bool:
        """True when the guide exists (the leg is connected on the fine grid)."""
        return len(self.polyline) > 0


@dataclass(frozen=True, eq=False)
class CoarseMap:
    """Per-grid coarse data shared by all legs: the coarse free mask and the fine clearances."""

    factor: int
    free: np.ndarray
    d2: np.ndarray  # (H, W) int64 squared clearance of the fine grid (fields.edt_sq)

    @property
    def best(self) -> np.ndarray:
        """(H', W', 2) the free fine cell of largest clearance in every block (dense; for tests)."""
        hc, wc = self.free.shape
        out = np.empty((hc, wc, 2), dtype=np.int64)
        for i in range(hc):
            for j in range(wc):
                out[i, j] = _block_best(self.d2, self.factor, i, j)
        return out


@njit(cache=True, nogil=True)
def _coarse_free(free: np.ndarray, factor: int) -> np.ndarray:
    """Conservative coarse mask: free iff all its fine cells are in bounds and free."""
    h, w = free.shape
    hc, wc = -(-h // factor), -(-w // factor)
    out = np.ones((hc, wc), dtype=np.bool_)
    for r in range(hc * factor):
        for c in range(wc * factor):
            if r >= h or c >= w or not free[r, c]:
                out[r // factor, c // factor] = False
    return out


@njit(cache=True, nogil=True)
def _block_best(d2: np.ndarray, factor: int, i: int, j: int) -> np.ndarray:
    """The fine cell of largest clearance in block (i, j), lowest row-major index on ties.

    A block with no free cell gives its first in-bounds cell (clearance 0), as an argmax over
    the block's clearances would.
    """
    h, w = d2.shape
    best = -1
    out = np.empty(2, dtype=np.int64)
    for r in range(i * factor, min((i + 1) * factor, h)):
        for c in range(j * factor, min((j + 1) * factor, w)):
            if d2[r, c] > best:
                best = d2[r, c]
                out[0] = r
                out[1] = c
    return out


@njit(cache=True, nogil=True)
def _best_of_blocks(d2: np.ndarray, child: np.ndarray, hc: int, wc: int) -> np.ndarray:
    """Each block's best cell from its (up to four) children's best cells: the largest
    clearance, then the lowest flat index, which is the row-major scan's first maximum. The
    children are the level below (`child`, flat indices) or, when `child` is empty, the fine
    cells themselves."""
    h, w = d2.shape
    fine = child.shape[0] == 0
    ch, cw = (h, w) if fine else (child.shape[0], child.shape[1])
    out = np.empty((hc, wc), dtype=np.int64)
    for i in range(hc):
        for j in range(wc):
            best = -1
            val = -1
            for a in range(2 * i, min(2 * i + 2, ch)):
                for b in range(2 * j, min(2 * j + 2, cw)):
                    k = a * w + b if fine else child[a, b]
                    v = d2[k // w, k % w]
                    if v > val or (v == val and k < best):
                        val = v
                        best = k
            out[i, j] = best
    return out


def block_best_level(d2: np.ndarray, child: np.ndarray | None, child_factor: int,
                     shape: tuple[int, int]) -> np.ndarray:
    """The best cell of every block of the next pyramid level (block size 2 * child_factor),
    as flat fine indices: from the fine grid for the first level, else from the level below."""
    table = _NO_TABLE if child is None else child
    return _best_of_blocks(d2, table, shape[0], shape[1])


@njit(cache=True, nogil=True)
def _reaches(free: np.ndarray, factor: int, blocks: np.ndarray, sr: int, sc: int, tr: int,
             tc: int, to_block: bool) -> bool:
    """4-connected search from (sr, sc) inside the given coarse blocks: does it reach the
    cell (tr, tc), or with `to_block` any cell of the block holding (tr, tc)?

    Its state covers only the blocks' bounding box, so a call costs what those blocks hold.
    """
    h, w = free.shape
    b0, b1 = blocks[:, 0].min(), blocks[:, 0].max()
    c0, c1 = blocks[:, 1].min(), blocks[:, 1].max()
    allowed = np.zeros((b1 - b0 + 1, c1 - c0 + 1), dtype=np.bool_)
    for k in range(blocks.shape[0]):
        allowed[blocks[k, 0] - b0, blocks[k, 1] - c0] = True
    r_lo, c_lo = b0 * factor, c0 * factor
    seen = np.zeros(((b1 - b0 + 1) * factor, (c1 - c0 + 1) * factor), dtype=np.bool_)
    if not (b0 <= sr // factor <= b1 and c0 <= sc // factor <= c1):
        return False
    stack = np.empty((blocks.shape[0] * factor * factor + 4, 2), dtype=np.int64)
    stack[0, 0] = sr
    stack[0, 1] = sc
    seen[sr - r_lo, sc - c_lo] = True
    n = 1
    while n > 0:
        n -= 1
        r, c = stack[n, 0], stack[n, 1]
        if (r == tr and c == tc) or (to_block and r // factor == tr // factor
                                     and c // factor == tc // factor):
            return True
        for k in range(4):
            rr = r + (1 if k == 0 else (-1 if k == 1 else 0))
            cc = c + (1 if k == 2 else (-1 if k == 3 else 0))
            if rr < 0 or rr >= h or cc < 0 or cc >= w or not free[rr, cc]:
                continue
            br, bc = rr // factor - b0, cc // factor - c0
            if br < 0 or br >= allowed.shape[0] or bc < 0 or bc >= allowed.shape[1]:
                continue
            if not allowed[br, bc] or seen[rr - r_lo, cc - c_lo]:
                continue
            seen[rr - r_lo, cc - c_lo] = True
            stack[n, 0] = rr
            stack[n, 1] = cc
            n += 1
    return False


@njit(cache=True, nogil=True)
def _with_corners(blocks: np.ndarray) -> np.ndarray:
    """The blocks of a coarse step (one or two), plus the two orthogonal blocks beside a
    diagonal step, through which the fine cells of its two blocks connect."""
    if blocks.shape[0] < 2 or (blocks[0, 0] == blocks[1, 0] or blocks[0, 1] == blocks[1, 1]):
        return blocks
    out = np.empty((4, 2), dtype=np.int64)
    out[:2] = blocks[:2]
    out[2, 0], out[2, 1] = blocks[0, 0], blocks[1, 1]
    out[3, 0], out[3, 1] = blocks[1, 0], blocks[0, 1]
    return out


@njit(cache=True, nogil=True)
def _coarse_leg(free: np.ndarray, d2: np.ndarray, cfree: np.ndarray, factor: int, sr: int,
                sc: int, tr: int, tc: int, g: np.ndarray, f: np.ndarray, order: np.ndarray,
                parent: np.ndarray, pos: np.ndarray, heap: np.ndarray, touched: np.ndarray,
                best: np.ndarray) -> tuple[np.ndarray, bool]:
    """Coarse A* (s and t blocks forced free) mapped to fine cells, s first and t last.

    Returns (polyline, local): an empty polyline when the coarse grid has no path; `local` is
    True when the chain provably connects s to t on the fine grid (s and t reach its inner
    all-free blocks, and every diagonal step has an all-free orthogonal block beside it);
    otherwise only a fine search can tell whether the leg is feasible at all.
    """
    cs_r, cs_c, ct_r, ct_c = sr // factor, sc // factor, tr // factor, tc // factor
    forced = np.empty((2, 2), dtype=np.int64)
    forced[0, 0], forced[0, 1], forced[1, 0], forced[1, 1] = cs_r, cs_c, ct_r, ct_c
    path, _ = astar_core(cfree, cs_r, cs_c, ct_r, ct_c, forced, g, f, order, parent, pos, heap,
                         touched)
    m = path.shape[0]
    if m == 0:
        return np.empty((0, 2), dtype=np.int64), False
    out = np.empty((m + 2, 2), dtype=np.int64)
    out[0, 0] = sr
    out[0, 1] = sc
    w = d2.shape[1]
    for k in range(m):
        if best.shape[0] > 0:  # the level's precomputed table
            flat = best[path[k, 0], path[k, 1]]
            out[k + 1, 0] = flat // w
            out[k + 1, 1] = flat % w
        else:
            out[k + 1] = _block_best(d2, factor, path[k, 0], path[k, 1])
    out[m + 1, 0] = tr
    out[m + 1, 1] = tc
    if m <= 2:
        return out, _reaches(free, factor, _with_corners(path), sr, sc, tr, tc, False)
    local = (_reaches(free, factor, _with_corners(path[:2]), sr, sc, factor * path[1, 0],
                      factor * path[1, 1], True)
             and _reaches(free, factor, _with_corners(path[m - 2:]), tr, tc,
                          factor * path[m - 2, 0], factor * path[m - 2, 1], True))
    for k in range(1, m - 2):
        a0, a1, b0, b1 = path[k, 0], path[k, 1], path[k + 1, 0], path[k + 1, 1]
        if a0 != b0 and a1 != b1 and not (cfree[a0, b1] or cfree[b0, a1]):
            local = False
    return out, local


def coarse_free(free: np.ndarray, factor: int = 2) -> np.ndarray:
    """Conservative coarse mask: free iff all its fine cells are free (off-map = blocked)."""
    if factor < 1:
        raise ValueError(f"coarse factor must be >= 1, got {factor}")
    return _coarse_free(np.ascontiguousarray(free, dtype=np.bool_), int(factor))


def coarse_map(grid: OccupancyGrid, factor: int = 2, d2: np.ndarray | None = None) -> CoarseMap:
    """The coarse mask and the fine squared clearance (computed here unless given)."""
    if d2 is None:
        d2 = edt_sq(grid.free)
    return CoarseMap(factor=factor, free=coarse_free(grid.free, factor), d2=d2)


def _make_guide(polyline: np.ndarray, coarse: bool, factor: int = 2) -> Guide:
    """Wrap a polyline (consecutive duplicates dropped) into a read-only Guide."""
    poly = dedupe_consecutive(polyline)
    poly.setflags(write=False)
    return Guide(polyline=poly, length=polyline_length(poly), coarse=coarse, factor=factor)


def coarse_search(grid: OccupancyGrid, d2: np.ndarray, cfree: np.ndarray, factor: int,
                  s: tuple[int, int], t: tuple[int, int], best: np.ndarray | None = None
                  ) -> tuple[np.ndarray, bool]:
    """`_coarse_leg` on search state borrowed from the coarse shape's pools (reset on exit);
    `best` is the level's table of block cells when the map's pyramid has one."""
    n = (cfree.shape[0] * cfree.shape[1],)
    pools = [grid_pool(n, name, dtype, fill) for name, dtype, fill in SEARCH_STATE]
    arrays = [p.borrow() for p in pools]
    try:
        table = _NO_TABLE if best is None else best
        return _coarse_leg(grid.free, d2, cfree, factor, s[0], s[1], t[0], t[1], *arrays, table)
    finally:
        for p, a in zip(pools, arrays, strict=True):
            p.give_back(a)


_NO_TABLE = np.zeros((0, 0), dtype=np.int64)

SEARCH_STATE = (("astar-g", np.float64, np.inf), ("astar-f", np.float64, None),
                 ("astar-order", np.int64, None), ("astar-parent", np.int64, None),
                 ("astar-pos", np.int64, -1), ("astar-heap", np.int64, None),
                 ("astar-touched", np.int64, None))
"""The coarse A*'s arrays: name, dtype and the fill each must have on entry (None: any)."""


def _leg_ends(grid: OccupancyGrid, s: Sequence[int] | np.ndarray,
              t: Sequence[int] | np.ndarray) -> tuple[tuple[int, int], tuple[int, int],
                                                      Guide | None]:
    """The leg's ends as int pairs, and its guide when no search is needed (an end blocked:
    infeasible; s == t: the one-cell guide)."""
    s = (int(s[0]), int(s[1]))
    t = (int(t[0]), int(t[1]))
    if not (grid.is_free(*s) and grid.is_free(*t)):
        return s, t, _infeasible()
    if s == t:
        return s, t, _make_guide(np.array([s], dtype=np.int64), coarse=True)
    return s, t, None


def _infeasible() -> Guide:
    """The empty guide of a leg with no fine-grid path."""
    return Guide(polyline=_EMPTY, length=math.inf, coarse=False)


def leg_guide(
    grid: OccupancyGrid,
    s: Sequence[int] | np.ndarray,
    t: Sequence[int] | np.ndarray,
    factor: int = 2,
    cmap: CoarseMap | None = None,
) -> Guide:
    """Guide for the leg s -> t: coarse A* guide, else fine A* cells, else infeasible (empty).

    A leg is feasible when s and t are 4-connected on the fine grid (the moves of 8-connected
    A* without corner cutting). The coarse guide is kept whenever the leg is feasible; that is
    certain without any fine search when s and t connect to the coarse chain inside its end
    blocks, and otherwise settled by fine A*. `cmap` (from `coarse_map(grid, factor)`) lets
    several legs of one grid share the coarse mask and the clearances.
    """
    s, t, trivial = _leg_ends(grid, s, t)
    if trivial is not None:
        return trivial
    if cmap is None or cmap.factor != factor:
        cmap = coarse_map(grid, factor)
    poly, local = coarse_search(grid, cmap.d2, cmap.free, factor, s, t)
    if len(poly) and local:
        return _make_guide(poly, coarse=True)
    fine = astar(grid.free, s, t)
    if not fine.found:
        return _infeasible()
    if len(poly):
        return _make_guide(poly, coarse=True)
    return _make_guide(fine.cells, coarse=False)


def mission_guides(grid: OccupancyGrid, poses: np.ndarray, factor: int = 2,
                   d2: np.ndarray | None = None, cfree: np.ndarray | None = None
                   ) -> list[Guide]:
    """One guide per leg (poses[j], poses[j+1]), sharing one coarse precomputation (the
    coarse mask `cfree` of this factor when the map's preparation already has it)."""
    poses = np.asarray(poses, dtype=np.int64).reshape(-1, 2)
    if cfree is None:
        cmap = coarse_map(grid, factor, d2)
    else:
        cmap = CoarseMap(factor=factor, free=cfree, d2=edt_sq(grid.free) if d2 is None else d2)
    return [leg_guide(grid, poses[j], poses[j + 1], factor, cmap) for j in range(len(poses) - 1)]


def top_factor(levels: Sequence, h: float, ratio: float) -> int:
    """The coarsest pyramid block size a guide may use: the largest level factor <= h / ratio
    (at least the finest level), so guide vertices stay well inside the support scale h."""
    best = levels[0].factor
    for lv in levels:
        if lv.factor <= max(h / ratio, 2.0):
            best = max(best, lv.factor)
    return best


def _block_labels(lv, block: tuple[int, int]) -> set[int]:
    """Component labels a forced-free block joins: its own, or its free 4-neighbours'."""
    r, c = block
    hc, wc = lv.free.shape
    if lv.free[r, c]:
        return {int(lv.labels[r, c])}
    out = set()
    for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        rr, cc = r + dr, c + dc
        if 0 <= rr < hc and 0 <= cc < wc and lv.free[rr, cc]:
            out.add(int(lv.labels[rr, cc]))
    return out


def _level_connects(lv, s: tuple[int, int], t: tuple[int, int]) -> bool:
    """Can the coarse A* of this level (s and t blocks forced free) find a path at all?"""
    bs = (s[0] // lv.factor, s[1] // lv.factor)
    bt = (t[0] // lv.factor, t[1] // lv.factor)
    if abs(bs[0] - bt[0]) + abs(bs[1] - bt[1]) <= 1:
        return True
    return bool(_block_labels(lv, bs) & _block_labels(lv, bt))


def _region_guide(regions: RegionGraph, s: tuple[int, int], t: tuple[int, int]) -> Guide:
    """The region graph's chain for s -> t (exact: no chain, no fine path)."""
    route = pulled_route(regions, s, t)
    if not len(route):
        return _infeasible()
    return _make_guide(route, coarse=True, factor=regions.factor)


def multires_guide(grid: OccupancyGrid, d2: np.ndarray, levels: Sequence,
                   labels: np.ndarray | None, s: Sequence[int] | np.ndarray,
                   t: Sequence[int] | np.ndarray, top: int,
                   regions: RegionGraph | None = None) -> Guide:
    """The leg's guide from the map's region graph when its blocks are coarser than `top`
    (large maps: the cheaper search), else from the coarsest pyramid level (block size
    <= top) that connects it.

    Levels are tried from `top` down; a level whose components cannot join s and t is skipped
    without a search. The first coarse chain that provably connects s to t is the guide. When
    none does, the fine components `labels` (None after a map change: fine A* decides) tell
    whether the leg is feasible at all; a feasible leg keeps the finest coarse chain found,
    else the region graph's chain (exact connectivity), else (no region graph) the fine A*
    path. The search state is borrowed, so a guide costs what its searches expand, not the
    map's area.
    """
    s, t, trivial = _leg_ends(grid, s, t)
    if trivial is not None:
        return trivial
    fallback, fallback_factor = None, 0
    if regions is not None and regions.factor > top:
        return _region_guide(regions, s, t)
    for lv in sorted((lv for lv in levels if lv.factor <= top), key=lambda lv: -lv.factor):
        if not _level_connects(lv, s, t):
            continue
        poly, local = coarse_search(grid, d2, lv.free, lv.factor, s, t, lv.best)
        if not len(poly):
            continue
        if local:
            return _make_guide(poly, coarse=True, factor=lv.factor)
        fallback, fallback_factor = poly, lv.factor
    if labels is not None:
        if labels[s] == 0 or labels[s] != labels[t]:
            return _infeasible()
        if fallback is not None:
            return _make_guide(fallback, coarse=True, factor=fallback_factor)
    if regions is not None:
        return _region_guide(regions, s, t)
    fine = astar(grid.free, s, t)
    if not fine.found:
        return _infeasible()
    if fallback is not None:
        return _make_guide(fallback, coarse=True, factor=fallback_factor)
    return _make_guide(fine.cells, coarse=False)


@njit(cache=True, nogil=True)
def _resample(poly: np.ndarray, total: float, spacing: float) -> np.ndarray:
    """Cells at arc lengths spacing, 2 spacing, ... < total along the polyline (its midpoint
    when there is none), rounded half-to-even, consecutive duplicates dropped."""
    n = int(np.floor(total / spacing)) if total > 0 else 0
    pos = np.empty(max(n, 1), dtype=np.float64)
    m = 0
    for i in range(1, n + 1):
        x = spacing * i
        if x < total - 1e-9:
            pos[m] = x
            m += 1
    if m == 0:
        pos[0] = 0.5 * total
        m = 1
    k = poly.shape[0]
    cum = np.zeros(k, dtype=np.float64)
    for i in range(1, k):
        dr = float(poly[i, 0] - poly[i - 1, 0])
        dc = float(poly[i, 1] - poly[i - 1, 1])
        cum[i] = cum[i - 1] + np.sqrt(dr * dr + dc * dc)
    out = np.empty((m, 2), dtype=np.int64)
    o = 0
    seg = 0
    for j in range(m):
        x = pos[j]
        if k == 1:
            r, c = float(poly[0, 0]), float(poly[0, 1])
        else:  # as np.interp: the last vertex with cum <= x starts the piece
            while seg < k - 2 and cum[seg + 1] <= x:
                seg += 1
            span = cum[seg + 1] - cum[seg]
            slope_r = (poly[seg + 1, 0] - poly[seg, 0]) / span if span > 0 else 0.0
            slope_c = (poly[seg + 1, 1] - poly[seg, 1]) / span if span > 0 else 0.0
            r = slope_r * (x - cum[seg]) + poly[seg, 0]
            c = slope_c * (x - cum[seg]) + poly[seg, 1]
        rr, cc = int(np.rint(r)), int(np.rint(c))
        if o > 0 and out[o - 1, 0] == rr and out[o - 1, 1] == cc:
            continue
        out[o, 0] = rr
        out[o, 1] = cc
        o += 1
    return out[:o]


def guide_samples(guide: Guide, spacing: float) -> np.ndarray:
    """Guide samples u_k: arc-length resampling every `spacing`, endpoints excluded, as cells.

    A feasible guide shorter than `spacing` yields its arc-length midpoint as the single sample.
    """
    if not spacing > 0:
        raise ValueError(f"spacing must be > 0, got {spacing}")
    if not guide.feasible:
        return _EMPTY.copy()
    return _resample(np.ascontiguousarray(guide.polyline, dtype=np.int64), float(guide.length),
                     float(spacing))


def stacked_polylines(guides: Sequence[Guide]) -> tuple[np.ndarray, np.ndarray]:
    """The feasible guides' vertices back to back, and where each guide starts (n + 1 offsets)."""
    polys = [g.polyline for g in guides if g.feasible]
    starts = np.zeros(len(polys) + 1, dtype=np.int64)
    np.cumsum([len(p) for p in polys], out=starts[1:])
    stacked = np.concatenate(polys).astype(np.int64) if polys else _EMPTY.copy()
    return np.ascontiguousarray(stacked), starts


def guide_cells(guide: Guide) -> np.ndarray:
    """Unique cells (k, 2), row-major sorted, of the polyline's supercover (for the flow field)."""
    if not guide.feasible:
        return _EMPTY.copy()
    stacked, starts = stacked_polylines([guide])
    h, w = (int(x) + 1 for x in stacked.max(axis=0))  # a supercover stays in its vertices' box
    cells = _leg_cells(stacked, starts, h, w, np.zeros((h, w), dtype=np.int32),
                       np.full((h, w), -1, dtype=np.int32))
    keys = np.sort(cells[:, 0] * w + cells[:, 1])
    return np.stack([keys // w, keys % w], axis=1).astype(np.int64)


def leg_counts(guides: Sequence[Guide], shape: tuple[int, int]) -> np.ndarray:
    """K(x): how many legs' guide cells (supercover, unique per leg) include x."""
    count = np.zeros(shape, dtype=np.int32)
    leg_cells(*stacked_polylines(guides), shape[0], shape[1], count)
    return count.astype(np.float64)
