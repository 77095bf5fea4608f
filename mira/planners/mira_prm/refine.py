"""EvidenceAlignedRefine (spec 7.4): turn a leg's diagnosis into a small batch of new node cells.

Priority order: 1 disconnection -> bridge anchors; 2 support gap -> sparse guide regions;
3 path-guide deviation -> separated guide regions; 4 detour -> distributed guide support
(the only random step); 5 gate fired but nothing active -> 4. Every position is snapped to the
max-clearance free cell of its 3x3 neighbourhood; duplicates and existing nodes are skipped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from mira.grid.occupancy import OccupancyGrid
from mira.planners.kernels import (
    cumulative_arc,
    nearest_distance,
    nearest_index,
    points_at_arc,
    project_arc,
    snap_cells,
)
from mira.planners.mira_prm.diagnose import Diagnosis

KINDS = ("bridge", "sparse", "separated", "distributed")
_NO_LINK = (-1, -1)


@dataclass(frozen=True)
class RefineConfig:
    """Constants of the refinement (spec 7.4 / section 10 defaults); distances are in units of h."""

    b_batch: int = 8  # max cells per batch
    rho_s: float = 1.0  # support radius (A-/B-supported samples; sparse threshold)
    uf_trigger: float = 0.15  # support gap iff Uf >= uf_trigger or severe
    dev_trigger: float = 1.0  # deviation iff Dev >= dev_trigger
    dt_trigger: float = 0.15  # detour iff Dt >= dt_trigger
    sep_dist: float = 1.0  # a sample is separated when farther than sep_dist*h from the path
    nms: float = 0.5  # NMS radius for sparse / separated picks
    detour_drop: float = 0.5  # distributed positions closer than this to a node are dropped


@dataclass(frozen=True, eq=False)
class Placement:
    """A batch of new node cells, their evidence kinds, and extra link targets for bridges."""

    cells: np.ndarray  # (k, 2) int64, free, distinct, none an existing node
    kinds: tuple[str, ...]  # per cell, one of KINDS
    bridge_links: np.ndarray  # (k, 2) int64 (nearest comp(s) node, nearest comp(t) node) or -1

    def __len__(self) -> int:
        """Number of placed cells."""
        return int(len(self.cells))


def empty_placement() -> Placement:
    """A placement with no cells."""
    return Placement(np.zeros((0, 2), np.int64), (), np.zeros((0, 2), np.int64))


# --------------------------------------------------------------------------------------------
# snapping


def snap_with_mask(grid: OccupancyGrid, cells: np.ndarray, clearance: np.ndarray | None = None
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Snap positions to the max-clearance free cell of their 3x3; returns (snapped, keep).

    Positions are rounded and clipped into the grid first. `snapped` has one row per input;
    `keep[i]` is False when the 3x3 around position i holds no free cell (its row is then
    meaningless). Ties go to the lowest row-major index.
    """
    pos = np.ascontiguousarray(np.asarray(cells, dtype=np.float64).reshape(-1, 2))
    return snap_cells(grid.free, grid.clearance if clearance is None else clearance, pos)


def snap(grid: OccupancyGrid, cells: np.ndarray) -> np.ndarray:
    """Snap positions to the max-clearance free cell of their 3x3, filtering out failures.

    Returns the (k', 2) int64 snapped cells of the inputs whose 3x3 has a free cell, in input
    order (use `snap_with_mask` to keep the correspondence).
    """
    snapped, keep = snap_with_mask(grid, cells)
    return snapped[keep]


# --------------------------------------------------------------------------------------------
# guide geometry


def _clean_guide(guide: np.ndarray) -> np.ndarray:
    """The guide as float (k, 2) without consecutive duplicate vertices."""
    g = np.asarray(guide, dtype=np.float64).reshape(-1, 2)
    if len(g) < 2:
        return g
    keep = np.r_[True, np.any(np.diff(g, axis=0) != 0.0, axis=1)]
    return g[keep]


def _cumulative_arc(guide: np.ndarray) -> np.ndarray:
    """Arc length at each guide vertex (first is 0)."""
    if len(guide) == 0:
        return np.zeros(0)
    return cumulative_arc(np.ascontiguousarray(guide, dtype=np.float64))


def _points_at_arc(guide: np.ndarray, cum: np.ndarray,
                   arc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Positions and unit normals of the guide at the given arc lengths (clipped to [0, L])."""
    arc = np.ascontiguousarray(np.asarray(arc, dtype=np.float64).reshape(-1))
    return points_at_arc(np.ascontiguousarray(guide, dtype=np.float64), cum, arc)


def _project_arc(guide: np.ndarray, cum: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Arc length of the closest guide point to each point, made non-decreasing along the list."""
    pts = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 2))
    if len(pts) == 0 or len(guide) < 2:
        return np.zeros(len(pts))
    return project_arc(np.ascontiguousarray(guide, dtype=np.float64), cum, pts)


# --------------------------------------------------------------------------------------------
# the batch being filled


@dataclass
class _Batch:
    """Mutable state while filling one placement: picks so far and the existing-node index."""

    grid: OccupancyGrid
    nodes: np.ndarray
    cap: int
    clearance: np.ndarray | None = None  # any array ordered like the clearance (e.g. its square)
    node_at: np.ndarray | None = None  # (H, W) node index per cell, -1 where none
    taken: set = field(default_factory=set)
    cells: list = field(default_factory=list)
    kinds: list = field(default_factory=list)
    links: list = field(default_factory=list)

    def __post_init__(self) -> None:
        """Index the existing nodes (rounded-cell set)."""
        self.nodes = np.ascontiguousarray(self.nodes, dtype=np.float64)
        if self.node_at is None:
            self.taken = {tuple(c) for c in np.rint(self.nodes).astype(np.int64).tolist()}

    @property
    def full(self) -> bool:
        """True once the batch holds `cap` cells."""
        return len(self.cells) >= self.cap

    def node_distances(self, cells: np.ndarray) -> np.ndarray:
        """Distance from each cell to the nearest existing node (inf without nodes)."""
        if len(self.nodes) == 0 or len(cells) == 0:
            return np.full(len(cells), math.inf)
        return nearest_distance(_f64(cells), self.nodes)

    def pick_distance(self, cell: np.ndarray) -> float:
        """Distance from a cell to the nearest cell already picked in this batch."""
        if not self.cells:
            return math.inf
        return float(np.hypot(*(np.asarray(self.cells) - cell).T).min())

    def add(self, cell: np.ndarray, kind: str, link: tuple[int, int] = _NO_LINK) -> bool:
        """Append a snapped cell unless the batch is full or the cell is a node or a pick."""
        key = (int(cell[0]), int(cell[1]))
        if self.full or key in self.taken or (self.node_at is not None
                                              and self.node_at[key] >= 0):
            return False
        self.taken.add(key)
        self.cells.append(key)
        self.kinds.append(kind)
        self.links.append(link)
        return True

    def placement(self) -> Placement:
        """Freeze the batch into a Placement."""
        if not self.cells:
            return empty_placement()
        return Placement(np.asarray(self.cells, np.int64).reshape(-1, 2), tuple(self.kinds),
                         np.asarray(self.links, np.int64).reshape(-1, 2))


# --------------------------------------------------------------------------------------------
# the four evidence types


def _f64(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(a, dtype=np.float64).reshape(-1, 2))


def _bridge_positions(samples: np.ndarray, guide: np.ndarray, nodes_a: np.ndarray,
                      nodes_b: np.ndarray,
                      h: float, b: int, rho_s: float) -> np.ndarray:
    """Evenly spaced anchors on the guide arc between the last A- and first B-supported sample."""
    cum = _cumulative_arc(guide)
    arcs = _project_arc(guide, cum, samples)
    radius = rho_s * h
    pts = _f64(samples)
    sup_a = np.flatnonzero(nearest_distance(pts, nodes_a) <= radius) if len(pts) else []
    sup_b = np.flatnonzero(nearest_distance(pts, nodes_b) <= radius) if len(pts) else []
    arc_a = arcs[sup_a[-1]] if len(sup_a) else 0.0  # s itself is an A node
    arc_b = arcs[sup_b[0]] if len(sup_b) else cum[-1]  # t itself is a B node
    lo, hi = min(arc_a, arc_b), max(arc_a, arc_b)
    n = min(b, math.ceil((hi - lo) / (h / 2.0)) + 1)
    return _points_at_arc(guide, cum, np.linspace(lo, hi, n))[0]


def _fallback_bridge_positions(nodes_a: np.ndarray, nodes_b: np.ndarray, h: float,
                               b: int) -> np.ndarray:
    """No guide: midpoints of n equal pieces of the segment between the closest A-B node pair."""
    dist, j = nearest_distance(nodes_a, nodes_b), nearest_index(nodes_a, nodes_b)
    i = int(np.argmin(dist))
    pa, pb = nodes_a[i], nodes_b[int(j[i])]
    n = min(b, max(1, math.ceil(float(dist[i]) / (h / 2.0))))
    frac = (np.arange(n) + 0.5) / n
    return pa + frac[:, None] * (pb - pa)


def _add_bridges(batch: _Batch, samples: np.ndarray, guide: np.ndarray, comp: np.ndarray,
                 s_idx: int, t_idx: int, h: float, cfg: RefineConfig) -> None:
    """Priority 1: deterministic bridge anchors between comp(s) and comp(t) (none if equal)."""
    if comp[s_idx] == comp[t_idx]:
        return
    idx_a = np.flatnonzero(comp == comp[s_idx])
    idx_b = np.flatnonzero(comp == comp[t_idx])
    nodes_a, nodes_b = _f64(batch.nodes[idx_a]), _f64(batch.nodes[idx_b])
    if len(guide):
        pos = _bridge_positions(samples, guide, nodes_a, nodes_b, h, batch.cap, cfg.rho_s)
    else:
        pos = _fallback_bridge_positions(nodes_a, nodes_b, h, batch.cap)
    snapped, keep = snap_with_mask(batch.grid, pos, batch.clearance)
    cells = snapped[keep]
    if len(cells) == 0:
        return
    near_a = idx_a[nearest_index(_f64(cells), nodes_a)]
    near_b = idx_b[nearest_index(_f64(cells), nodes_b)]
    for cell, a, b in zip(cells, near_a.tolist(), near_b.tolist(), strict=True):
        batch.add(cell, "bridge", (a, b))


def _add_nms(batch: _Batch, samples: np.ndarray, order: np.ndarray, kind: str,
             min_dist: float) -> None:
    """Greedy NMS over ordered samples: keep cells >= min_dist from picks and existing nodes."""
    snapped, keep = snap_with_mask(batch.grid, samples[order], batch.clearance)
    cells = snapped[keep]
    far = batch.node_distances(cells) >= min_dist
    for cell in cells[far]:
        if batch.full:
            return
        if batch.pick_distance(cell) >= min_dist:
            batch.add(cell, kind)


def _add_sparse(batch: _Batch, diag: Diagnosis, samples: np.ndarray, h: float,
                cfg: RefineConfig) -> None:
    """Priority 2: guide samples with delta_u > rho_s, by delta_u descending, with NMS."""
    idx = np.flatnonzero(diag.delta > cfg.rho_s)
    order = idx[np.argsort(-diag.delta[idx], kind="stable")]
    _add_nms(batch, samples, order, "sparse", cfg.nms * h)


def _add_separated(batch: _Batch, diag: Diagnosis, samples: np.ndarray, h: float,
                   cfg: RefineConfig) -> None:
    """Priority 3: samples > sep_dist*h from the path, by distance (then delta_u) descending."""
    idx = np.flatnonzero(diag.path_dist > cfg.sep_dist * h)
    order = idx[np.lexsort((idx, -diag.delta[idx], -diag.path_dist[idx]))]
    _add_nms(batch, samples, order, "separated", cfg.nms * h)


def _add_distributed(batch: _Batch, guide: np.ndarray, h: float, rng: np.random.Generator,
                     cfg: RefineConfig) -> None:
    """Priority 4: guide points at arc fractions (i+0.5)/b, jittered along the local normal."""
    if len(guide) == 0:
        return
    cum = _cumulative_arc(guide)
    frac = (np.arange(batch.cap) + 0.5) / batch.cap
    pos, normal = _points_at_arc(guide, cum, frac * cum[-1])
    shift = rng.uniform(-h / 4.0, h / 4.0, size=batch.cap)
    snapped, keep = snap_with_mask(batch.grid, pos + shift[:, None] * normal,
                                   batch.clearance)
    cells = snapped[keep]
    for cell in cells[batch.node_distances(cells) >= cfg.detour_drop * h]:
        batch.add(cell, "distributed")


# --------------------------------------------------------------------------------------------
# entry point


def evidence_aligned_refine(grid: OccupancyGrid, diag: Diagnosis, samples: np.ndarray,
                            guide: np.ndarray, nodes: np.ndarray, comp: np.ndarray, s_idx: int,
                            t_idx: int, h: float, budget: int, rng: np.random.Generator,
                            cfg: RefineConfig = RefineConfig(),
                            clearance: np.ndarray | None = None,
                            node_at: np.ndarray | None = None) -> Placement:
    """Place at most min(budget, b_batch) new node cells where the diagnosis says they help.

    Stages run in the spec's priority order until the batch is full; the rng is used only by
    the distributed (detour) stage, and only when that stage is reached.
    """
    cap = min(int(budget), cfg.b_batch)
    if cap <= 0:
        return empty_placement()
    samples = np.asarray(samples, dtype=np.float64).reshape(-1, 2)
    if len(diag.delta) != len(samples) or len(diag.path_dist) != len(samples):
        raise ValueError("diagnosis and samples disagree on the number of guide samples")
    guide = _clean_guide(guide)
    nodes = np.asarray(nodes, dtype=np.float64).reshape(-1, 2)
    comp = np.asarray(comp, dtype=np.int64)
    batch = _Batch(grid, nodes, cap, clearance, node_at)

    disconnected = not diag.success
    gap = diag.unsupported_fraction >= cfg.uf_trigger or diag.severe
    deviated = diag.deviation >= cfg.dev_trigger
    detour = diag.detour >= cfg.dt_trigger
    if disconnected:
        _add_bridges(batch, samples, guide, comp, s_idx, t_idx, h, cfg)
    if gap and not batch.full:
        _add_sparse(batch, diag, samples, h, cfg)
    if deviated and not batch.full:
        _add_separated(batch, diag, samples, h, cfg)
    if (detour or not (disconnected or gap or deviated)) and not batch.full:
        _add_distributed(batch, guide, h, rng, cfg)
    return batch.placement()
