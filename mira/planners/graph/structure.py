"""LE-HG-PRM's explicit structure: ridge cells of the clearance map, doors, junctions, aisles.

All vectorised numpy/scipy (comparators.md section 7, a 2D adaptation [DC]). A free cell is a
ridge cell when C(x) >= 1.5 and, along at least one of the 4 axis pairs (vertical, horizontal,
two diagonals), C is a local maximum. Thinning to one cell is folded into that test: along the
axis, C(x) >= C(x + d) and C(x) > C(x - d), so of a plateau of equal values across a corridor
only one cell survives, and a cell whose C is flat along the corridor does not pass that axis.
Doors are ridge cells with C <= w_door (narrow passages), junctions ridge cells with >= 3 ridge
8-neighbours, aisles the other ridge cells. Each set is thinned by greedy non-maximum
suppression (NMS), computed exactly by parallel rounds: a candidate is kept when it is the
best ranked among the undecided candidates within the spacing, and its neighbours are then
suppressed; this gives the same set as the sequential greedy scan in rank order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from mira.grid.occupancy import OccupancyGrid

AXES = ((1, 0), (0, 1), (1, 1), (1, -1))
"""The 4 axis pairs of the ridge test: each offset d and its opposite -d."""

RING = ((-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1))
"""The 8 neighbours clockwise from north (Zhang-Suen's P2..P9)."""


@dataclass(frozen=True)
class StructureParams:
    """Structure-extraction settings (spec section 7 defaults)."""

    ridge_min: float = 1.5
    """Smallest clearance of a ridge cell."""
    w_door: float = 2.5
    """Ridge cells with C <= w_door are doors (narrow passages)."""
    door_spacing: float = 3.0
    """NMS spacing of door cells."""
    junction_spacing: float = 4.0
    """NMS spacing of junction cells."""
    s_sk: float = 6.0
    """Aisle subsampling spacing (Euclidean, standing in for arc spacing on the 1-cell ridge)."""


@dataclass(frozen=True)
class Structure:
    """The extracted structure: the ridge mask and the door, junction and aisle node cells."""

    ridge: np.ndarray
    doors: np.ndarray
    junctions: np.ndarray
    aisles: np.ndarray

    @property
    def counts(self) -> dict[str, int]:
        """Sizes for diagnostics."""
        return {"n_ridge": int(self.ridge.sum()), "n_doors": len(self.doors),
                "n_junctions": len(self.junctions), "n_aisle": len(self.aisles)}


def _shifted(padded: np.ndarray, dr: int, dc: int) -> np.ndarray:
    """View of a 1-padded array at offset (dr, dc) aligned with the unpadded grid."""
    h, w = padded.shape[0] - 2, padded.shape[1] - 2
    return padded[1 + dr:1 + dr + h, 1 + dc:1 + dc + w]


def ridge_mask(clearance: np.ndarray, free: np.ndarray, ridge_min: float = 1.5) -> np.ndarray:
    """Ridge cells: free, C >= ridge_min, a (thinned) local maximum of C along some axis pair."""
    c = np.asarray(clearance, dtype=np.float64)
    padded = np.pad(c, 1, mode="constant", constant_values=0.0)
    ridge = np.zeros(c.shape, dtype=bool)
    for dr, dc in AXES:
        ahead = _shifted(padded, dr, dc)
        behind = _shifted(padded, -dr, -dc)
        ridge |= (c >= ahead) & (c > behind)
    return ridge & np.asarray(free, dtype=bool) & (c >= ridge_min)


def _lut(step: int) -> np.ndarray:
    """Zhang-Suen deletion test of sub-iteration `step` for each 8-bit ring code."""
    out = np.zeros(256, dtype=bool)
    for code in range(256):
        n = [(code >> i) & 1 for i in range(8)]
        b = sum(n)
        a = sum(1 for i in range(8) if not n[i] and n[(i + 1) % 8])
        p2, p4, p6, p8 = n[0], n[2], n[4], n[6]
        if step == 0:
            shape = not (p2 and p4 and p6) and not (p4 and p6 and p8)
        else:
            shape = not (p2 and p4 and p8) and not (p2 and p6 and p8)
        out[code] = 2 <= b <= 6 and a == 1 and shape
    return out


_ZS = (_lut(0), _lut(1))
_DEGREE = np.array([bin(code).count("1") for code in range(256)], dtype=np.int64)
_CROSSINGS = np.array([sum(1 for i in range(8)
                           if not (code >> i) & 1 and (code >> ((i + 1) % 8)) & 1)
                       for code in range(256)], dtype=np.int64)


def ring_codes(padded: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """8-bit neighbour code (bit i = RING[i] is set) of flat cells `idx` of a 1-padded mask."""
    w = padded.shape[1]
    flat = padded.ravel()
    code = np.zeros(len(idx), dtype=np.int64)
    for i, (dr, dc) in enumerate(RING):
        code |= flat[idx + dr * w + dc].astype(np.int64) << i
    return code


def thin(mask: np.ndarray) -> np.ndarray:
    """Zhang-Suen thinning to a 1-cell-wide 8-connected skeleton (table-driven, vectorised)."""
    padded = np.pad(np.asarray(mask, dtype=bool), 1, mode="constant", constant_values=False)
    flat = padded.ravel()
    idx = np.flatnonzero(flat)
    changed = True
    while changed:
        changed = False
        for lut in _ZS:
            drop = lut[ring_codes(padded, idx)]
            if drop.any():
                flat[idx[drop]] = False
                idx = idx[~drop]
                changed = True
    return padded[1:-1, 1:-1].copy()


def skeleton_degree(skeleton: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per cell: (number of skeleton 8-neighbours, False->True transitions around its ring)."""
    padded = np.pad(np.asarray(skeleton, dtype=bool), 1, mode="constant", constant_values=False)
    h, w = skeleton.shape
    rr, cc = np.nonzero(skeleton)
    code = ring_codes(padded, (rr + 1) * (w + 2) + cc + 1)
    degree = np.zeros((h, w), dtype=np.int64)
    cross = np.zeros((h, w), dtype=np.int64)
    degree[rr, cc] = _DEGREE[code]
    cross[rr, cc] = _CROSSINGS[code]
    return degree, cross


def greedy_nms(cells: np.ndarray, rank: np.ndarray, spacing: float) -> np.ndarray:
    """Indices kept by greedy NMS in `rank` order (lower first): kept cells are >= spacing apart.

    Computed in parallel rounds over the candidate pairs closer than `spacing`: each round keeps
    every undecided candidate with no better-ranked undecided neighbour and suppresses the
    undecided neighbours of those kept; identical to the sequential greedy scan.
    """
    cells = np.asarray(cells, dtype=np.float64).reshape(-1, 2)
    m = len(cells)
    if m == 0:
        return np.empty(0, dtype=np.int64)
    order = np.argsort(np.asarray(rank, dtype=np.float64), kind="stable")
    prio = np.empty(m, dtype=np.int64)
    prio[order] = np.arange(m)
    pairs = cKDTree(cells).query_pairs(spacing - 1e-9, output_type="ndarray")
    a = np.concatenate([pairs[:, 0], pairs[:, 1]]).astype(np.int64)
    b = np.concatenate([pairs[:, 1], pairs[:, 0]]).astype(np.int64)
    state = np.zeros(m, dtype=np.int8)  # 0 undecided, 1 kept, -1 suppressed
    while True:
        und = state == 0
        if not und.any():
            break
        live = und[a] & und[b]
        a, b = a[live], b[live]
        blocked = np.zeros(m, dtype=bool)
        blocked[a[prio[b] < prio[a]]] = True
        keep = und & ~blocked
        state[keep] = 1
        state[b[keep[a]]] = -1
    kept = np.flatnonzero(state == 1)
    return kept[np.argsort(prio[kept], kind="stable")]


def _nms_cells(mask: np.ndarray, key: np.ndarray, spacing: float) -> np.ndarray:
    """Cells of `mask` thinned by greedy NMS, best (lowest key, then row-major) first."""
    flat = np.flatnonzero(mask.ravel())
    cells = np.column_stack(np.divmod(flat, mask.shape[1])).astype(np.int64)
    kept = greedy_nms(cells, key.ravel()[flat], spacing)
    return cells[kept]


def extract_structure(grid: OccupancyGrid, p: StructureParams | None = None) -> Structure:
    """Ridge, doors (narrowest first), junctions and aisle samples (widest first) of a grid."""
    p = p or StructureParams()
    c = grid.clearance
    ridge = thin(ridge_mask(c, grid.free, p.ridge_min))
    degree, cross = skeleton_degree(ridge)
    door = ridge & (c <= p.w_door) & (degree >= 2)
    junction = ridge & ~door & (degree >= 3) & (cross >= 3)
    aisle = ridge & ~door & ~junction
    return Structure(ridge=ridge,
                     doors=_nms_cells(door, c, p.door_spacing),
                     junctions=_nms_cells(junction, -c, p.junction_spacing),
                     aisles=_nms_cells(aisle, -c, p.s_sk))


def cap_structure(s: Structure, e: tuple[np.ndarray, np.ndarray, np.ndarray],
                  cap: int) -> tuple[np.ndarray, np.ndarray]:
    """Structure nodes under the cap: every door, then junctions, then aisles, lowest e first.

    `e` holds the heuristic excess of the doors, junctions and aisles. Doors are always all
    kept (they may exceed the cap on their own); the rest fills what is left of it. Returns
    (cells (k, 2), kind ids: 0 door, 1 junction, 2 aisle).
    """
    room = max(int(cap) - len(s.doors), 0)
    j_take = np.argsort(e[1], kind="stable")[:room]
    room -= len(j_take)
    a_take = np.argsort(e[2], kind="stable")[:room]
    cells = np.concatenate([s.doors, s.junctions[j_take], s.aisles[a_take]]).astype(np.int64)
    kinds = np.repeat(np.array([0, 1, 2], dtype=np.int64),
                      [len(s.doors), len(j_take), len(a_take)])
    return cells.reshape(-1, 2), kinds
