"""LE-HG-PRM: HG-PRM plus explicit structure nodes and edges (a 2D adaptation; section 7).

Per query (nothing persists): structure extraction on the clearance map (doors, junctions,
aisle samples; `mira.planners.graph.structure`), structure nodes capped at 0.5 n_le (doors first,
then junctions, then the aisle samples nearest the s-t corridor by e(x)), HG-PRM layered
samples up to n_le nodes, HG-PRM dynamic kNN plus structure edges (each structure node to its
4 nearest structure nodes), then HG-PRM's dynamic-weighted search, retries and shortcut.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from scipy.spatial import cKDTree

from mira.grid.occupancy import OccupancyGrid
from mira.planners.base import MissionResult, TimeBreakdown
from mira.planners.graph.structure import StructureParams, cap_structure, extract_structure
from mira.planners.hg_graph import HGPRMParams, LegContext, heuristic_excess
from mira.planners.hg_prm import HGPRMPlanner, LegOutcome, LegSeeds, plan_leg
from mira.planners.legwise import Mission


@dataclass(frozen=True)
class LEHGPRMParams:
    """LE-HG-PRM settings (spec section 13 defaults); `hg` drives connection, search, retry."""

    RANGES: ClassVar[dict] = {"n_le": (1, 2**31 - 1), "struct_frac": (0.0, 1.0),
        "struct_k": (1, 4096)}
    """Declared ranges (mira.planners.parameters; unlisted fields: their type's range)."""

    n_le: int = 300
    """Nodes per query: s, t, structure nodes and HG-PRM layered samples."""
    struct_frac: float = 0.5
    """Structure nodes are capped at floor(struct_frac n_le) (doors are always all kept)."""
    struct_k: int = 4
    """Structure edges: each structure node to this many nearest structure nodes."""
    structure: StructureParams = field(default_factory=StructureParams)
    """Ridge, door (w_door = 2.5), junction and aisle (s_sk = 6) extraction settings."""
    hg: HGPRMParams = field(default_factory=HGPRMParams)
    """HG-PRM's sampling layers, dynamic k, weighted A* and retry rounds (its n_hg unused)."""

    @property
    def n_struct(self) -> int:
        """The structure-node cap."""
        return int(math.floor(self.struct_frac * self.n_le))


LE_HG_PRM_PROFILES: dict[str, LEHGPRMParams] = {
    "default": LEHGPRMParams(),
    "frozen": LEHGPRMParams(n_le=120),
}


def structure_pairs(cells: np.ndarray, k: int) -> np.ndarray:
    """Local index pairs linking each structure node to its k nearest structure nodes."""
    m = len(cells)
    kq = min(k + 1, m)
    if kq <= 1:
        return np.empty((0, 2), dtype=np.int64)
    _, nb = cKDTree(cells.astype(np.float64)).query(cells.astype(np.float64), k=kq)
    src = np.broadcast_to(np.arange(m)[:, None], nb.shape)
    keep = nb != src
    return np.column_stack([src[keep], nb[keep]]).astype(np.int64)


def structure_seeds(ctx: LegContext, p: LEHGPRMParams) -> LegSeeds:
    """Per-query structure extraction and capping: the seed nodes and structure pairs."""
    st = extract_structure(ctx.grid, p.structure)
    e = tuple(heuristic_excess(c, ctx.s, ctx.t) for c in (st.doors, st.junctions, st.aisles))
    cells, kinds = cap_structure(st, e, p.n_struct)
    not_end = ~(np.all(cells == ctx.s, axis=1) | np.all(cells == ctx.t, axis=1))
    cells, kinds = cells[not_end], kinds[not_end]
    n_fill = max(p.n_le - 2 - len(cells), 0)
    diag = {**st.counts, "struct_doors": int((kinds == 0).sum()),
            "struct_junctions": int((kinds == 1).sum()),
            "struct_aisles": int((kinds == 2).sum()), "n_struct": len(cells)}
    return LegSeeds(cells, structure_pairs(cells, p.struct_k), n_fill, diag)


@dataclass
class LEHGPRMPlanner(HGPRMPlanner):
    """LE-HG-PRM, a clearly labelled 2D adaptation of the structure-aware HG-PRM.

    Source status: Wang et al., "LE-HG-PRM" (Robotics 2026, 15(7), 122) could not be read; the
    MIRA paper only says it adds explicit environmental structure to HG-PRM and rebuilds its
    graph per query. Adapted for 2D grids [DC]: ridge cells of the clearance map give doors
    (C <= 2.5, all kept), junctions (>= 3 ridge neighbours) and aisle samples (spacing 6),
    capped at 0.5 n_le and chained by structure edges (4 nearest); HG-PRM (also a 2D
    adaptation) does the rest. Structure is extracted per query; ceiling-exempt. The mission
    loop is HG-PRM's (a fresh graph per leg); only the leg's seeds differ.
    """

    params: LEHGPRMParams = field(default_factory=LEHGPRMParams)
    profile: str = "default"
    name: str = "le-hg-prm"

    @staticmethod
    def for_profile(profile: str) -> LEHGPRMPlanner:
        """The planner for a named profile ("default": n_le = 300, "frozen": n_le = 120)."""
        return LEHGPRMPlanner(params=LE_HG_PRM_PROFILES[profile], profile=profile)

    def plan_leg(self, grid: OccupancyGrid, s: tuple[int, int], t: tuple[int, int],
                 rng: np.random.Generator, deadline: float, times: TimeBreakdown) -> LegOutcome:
        """One query on its own structure-seeded heuristic-guided graph."""
        return plan_leg(grid, s, t, rng, self.params.hg, deadline, times,
                        seed_fn=lambda ctx: structure_seeds(ctx, self.params))

    def _finish(self, m: Mission, state: Any, result: MissionResult) -> None:
        """HG-PRM's mission diagnostics, plus the per-query node count n_le."""
        super()._finish(m, state, result)
        result.diagnostics["n_le"] = self.params.n_le
