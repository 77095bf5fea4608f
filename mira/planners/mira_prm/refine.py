"""EvidenceAlignedRefine (spec 7.4): turn a leg's diagnosis into a small batch of new node cells.

Priority order: 1 disconnection -> bridge anchors; 2 support gap -> sparse guide regions;
3 path-guide deviation -> separated guide regions; 4 detour -> distributed guide support
(the only random step); 5 gate fired but nothing active -> 4. Every position is snapped to the
max-clearance free cell of its 3x3 neighbourhood; duplicates and existing nodes are skipped.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from mira.grid.occupancy import OccupancyGrid
from mira.planners.graph.kernels import snap_cells
from mira.planners.mira_prm.diagnose import Diagnosis
from mira.planners.mira_prm.placement import (
    SEPARATED,
    SPARSE,
    stage_bridges,
    stage_distributed,
    stage_ranked,
)

KINDS = ("bridge", "sparse", "separated", "distributed")  # placement.py kind codes 0-3


@dataclass(frozen=True)
class RefineConfig:
    """Constants of the refinement (spec 7.4 / section 10 defaults); distances are in units of h."""

    RANGES: ClassVar[dict] = {"b_batch": (1, 10_000), "uf_trigger": (0.0, 1.0)}
    """Declared ranges (mira.planners.parameters; unlisted fields: their type's range)."""

    b_batch: int = 8  # max cells per batch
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
        return np.ascontiguousarray(g)
    keep = np.r_[True, np.any(np.diff(g, axis=0) != 0.0, axis=1)]
    return np.ascontiguousarray(g[keep])


def _f64(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(a, dtype=np.float64).reshape(-1, 2))


def _node_index(shape: tuple[int, int], nodes: np.ndarray) -> np.ndarray:
    """(H, W) index of the node at each cell (rounded positions), -1 where none."""
    at = np.full(shape, -1, dtype=np.int64)
    cells = np.rint(nodes).astype(np.int64)
    at[cells[:, 0], cells[:, 1]] = np.arange(len(cells))
    return at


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
    samples = _f64(samples)
    delta = np.ascontiguousarray(diag.delta, dtype=np.float64)
    path_dist = np.ascontiguousarray(diag.path_dist, dtype=np.float64)
    if len(delta) != len(samples) or len(path_dist) != len(samples):
        raise ValueError("diagnosis and samples disagree on the number of guide samples")
    guide = _clean_guide(guide)
    nodes = _f64(nodes)
    comp = np.ascontiguousarray(comp, dtype=np.int64)
    free = grid.free
    clear = grid.clearance if clearance is None else clearance
    at = _node_index(grid.shape, nodes) if node_at is None else node_at
    out = np.zeros((cap, 2), dtype=np.int64)
    kinds = np.zeros(cap, dtype=np.int64)
    links = np.full((cap, 2), -1, dtype=np.int64)
    n = 0

    disconnected = not diag.success
    gap = diag.unsupported_fraction >= cfg.uf_trigger or diag.severe
    deviated = diag.deviation >= cfg.dev_trigger
    detour = diag.detour >= cfg.dt_trigger
    if disconnected:
        n = stage_bridges(free, clear, at, samples, guide, nodes, comp, s_idx, t_idx, h,
                          diag.rho_s, out, kinds, links, n)
    if gap and n < cap:
        n = stage_ranked(free, clear, at, samples, nodes, delta, np.zeros(len(delta)),
                         diag.rho_s, SPARSE, cfg.nms * h, out, kinds, links, n)
    if deviated and n < cap:
        n = stage_ranked(free, clear, at, samples, nodes, path_dist, delta, cfg.sep_dist * h,
                         SEPARATED, cfg.nms * h, out, kinds, links, n)
    if (detour or not (disconnected or gap or deviated)) and n < cap and len(guide):
        shift = rng.uniform(-h / 4.0, h / 4.0, size=cap)
        n = stage_distributed(free, clear, at, guide, nodes, shift, cfg.detour_drop * h, out,
                              kinds, links, n)
    if n == 0:
        return empty_placement()
    return Placement(out[:n], tuple(KINDS[k] for k in kinds[:n]), links[:n])
