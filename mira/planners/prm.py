"""Uniform roadmaps: PRM (fixed k), PRM* (k-nearest, k = e(1 + 1/d) ln n) and PRM-Rebuild.

PRM and PRM* build one roadmap for the whole mission and reuse it for every leg; PRM-Rebuild
builds a fresh one per leg and discards it (the execution-mode control). Mission poses are
reserved nodes; the other nodes are free cells drawn uniformly without replacement. Under a
resident ceiling the roadmap has exactly `node_ceiling` nodes, never more.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from mira.grid.occupancy import OccupancyGrid
from mira.planners.base import (
    REASON_CEILING,
    REASON_NO_PATH,
    Budget,
    Counters,
    LegResult,
    MissionResult,
    TimeBreakdown,
    failed_leg,
)
from mira.planners.geometry.collision import polyline_length
from mira.planners.geometry.shortcut import shortcut_path
from mira.planners.graph.roadmap import NEIGHBOUR_RULES, NEIGHBOURS_CANDIDATES, Roadmap, RoadmapView
from mira.planners.legwise import LegwisePlanner, Mission
from mira.planners.parameters import Choices
from mira.planners.prepared import grid_pool, prepared

DEV_NODES = 420
"""Roadmap size without a ceiling (the development default; Exp.5's full rebuild has 420)."""


def prm_star_k(n: int, dim: int = 2) -> int:
    """k-nearest PRM* neighbour count: ceil(e (1 + 1/d) ln n)."""
    return int(math.ceil(math.e * (1.0 + 1.0 / dim) * math.log(max(n, 2))))


def unique_poses(poses: np.ndarray) -> np.ndarray:
    """Distinct poses in first-visit order (the reserved roadmap nodes)."""
    poses = np.asarray(poses, dtype=np.int64).reshape(-1, 2)
    first: dict[tuple[int, int], int] = {}
    keep = [first.setdefault(rc, i) == i for i, rc in enumerate(map(tuple, poses.tolist()))]
    return poses if all(keep) else poses[np.array(keep, dtype=bool)]


FREE_INDEX = "free-index"
"""Per-map preparation of the uniform samplers: the sorted flat indices of the free cells."""


def free_index(grid: OccupancyGrid) -> np.ndarray:
    """The map's sorted flat free-cell indices, built once per map (`prepared`)."""
    def build(g: OccupancyGrid) -> np.ndarray:
        flat = np.flatnonzero(g.free)
        flat.setflags(write=False)
        return flat

    return prepared(grid, FREE_INDEX, build)


def sample_uniform(grid: OccupancyGrid, reserved: np.ndarray, count: int,
                   rng: np.random.Generator) -> np.ndarray:
    """`count` distinct free cells outside `reserved`, uniformly without replacement.

    Draws positions among the free cells minus the reserved ones (in row-major order) and
    maps them through the map's free index, skipping the reserved positions: the same cells
    as drawing from an explicit list of the remaining free cells, without building one.
    """
    if count <= 0:
        return np.empty((0, 2), dtype=np.int64)
    flat = free_index(grid)
    res = np.asarray(reserved, dtype=np.int64).reshape(-1, 2)
    res_flat = np.unique(res[:, 0] * grid.width + res[:, 1])
    at = np.searchsorted(flat, res_flat)
    hit = at < len(flat)
    hit[hit] &= flat[at[hit]] == res_flat[hit]
    skip = at[hit]  # sorted positions of the reserved free cells in `flat`
    n = len(flat) - len(skip)
    count = min(count, n)
    pos = rng.choice(n, size=count, replace=False)
    pos = pos + np.searchsorted(skip - np.arange(len(skip)), pos, side="right")
    pick = flat[pos]
    return np.column_stack(np.unravel_index(pick, grid.shape)).astype(np.int64)


def run_leg_query(grid: OccupancyGrid, rm: Roadmap, s: int, t: int, times: TimeBreakdown,
                  counters: Counters) -> LegResult:
    """Query the roadmap for one leg and shortcut the path (shared by the roadmap planners)."""
    t0 = time.perf_counter()
    q = rm.query(s, t)
    t1 = time.perf_counter()
    times.queries += t1 - t0
    counters.search_expansions += q.expansions
    if not q.success:
        return failed_leg(REASON_NO_PATH, t1 - t0)
    waypoints, checks = shortcut_path(grid, q.cells)
    t2 = time.perf_counter()
    times.post += t2 - t1
    counters.collision_checks += checks
    return LegResult(True, waypoints, polyline_length(waypoints), raw_length=q.length,
                     collision_checks=checks, search_expansions=q.expansions, time_s=t2 - t0)


@dataclass
class PRMPlanner(LegwisePlanner):
    """Uniform PRM with a fixed k (`k=None`: PRM*'s k from the roadmap size)."""

    RANGES: ClassVar[dict] = {"k": (1, 4096), "n_nodes": (1, 2**31 - 1),
        "neighbours": Choices(NEIGHBOUR_RULES)}
    """Declared ranges (mira.planners.parameters; unlisted fields: their type's range)."""

    honours_ceiling: ClassVar[bool] = True
    accepts_updates: ClassVar[bool] = False

    name: str = "prm"
    profile: str = "default"
    k: int | None = 10
    n_nodes: int = DEV_NODES
    neighbours: str = NEIGHBOURS_CANDIDATES
    """How "k nearest" is read (graph.roadmap.NEIGHBOUR_RULES): the k nearest are the candidate
    pairs (the default), or "accepted": the nearest nodes until k edges are free."""

    def prepare_map(self, grid: OccupancyGrid) -> None:
        """Per-map preparation: the free-cell index its uniform sampler draws through, and
        the roadmap's node-index array (allocated once, like MIRA-PRM's scratch arrays)."""
        free_index(grid)
        grid_pool(grid.shape, "node_at", np.int32, -1).warm()

    def roadmap_size(self, budget: Budget) -> int:
        """n = the ceiling when there is one, else the profile's size."""
        return budget.node_ceiling if budget.node_ceiling is not None else self.n_nodes

    def k_for(self, n: int) -> int:
        """Neighbour count for an n-node roadmap."""
        return self.k if self.k is not None else prm_star_k(n)

    def build(self, grid: OccupancyGrid, reserved: np.ndarray, n: int,
              rng: np.random.Generator, times: TimeBreakdown) -> Roadmap:
        """Reserved nodes + uniform samples, connected by k-nearest pairs."""
        t0 = time.perf_counter()
        cells = np.vstack([reserved, sample_uniform(grid, reserved, n - len(reserved), rng)])
        rm = Roadmap(grid, capacity=len(cells), neighbours=self.neighbours)
        rm.add_nodes(cells)
        t1 = time.perf_counter()
        rm.connect_all(self.k_for(rm.n))
        times.sampling += t1 - t0
        times.connection += time.perf_counter() - t1
        return rm

    def _refusal(self, m: Mission) -> str | None:
        """The roadmap cannot hold the reserved mission poses."""
        return REASON_CEILING if len(unique_poses(m.poses)) > self.roadmap_size(m.budget) else None

    def _start(self, m: Mission) -> tuple[Roadmap, dict[tuple[int, int], int]]:
        """Build one roadmap for the whole mission; index its reserved pose nodes."""
        reserved = unique_poses(m.poses)
        rm = self.build(m.grid, reserved, self.roadmap_size(m.budget), m.rng, m.times)
        return rm, {tuple(c): i for i, c in enumerate(reserved.tolist())}

    def _leg(self, m: Mission, state: tuple[Roadmap, dict[tuple[int, int], int]],
             j: int) -> tuple[LegResult, bool]:
        """Answer leg j from the mission's roadmap."""
        rm, index = state
        s, t = (index[tuple(p.tolist())] for p in m.ends(j))
        return run_leg_query(m.grid, rm, s, t, m.times, m.counters), False

    def _finish(self, m: Mission, state: tuple[Roadmap, dict[tuple[int, int], int]],
                result: MissionResult) -> None:
        """Roadmap counters, k and the final roadmap."""
        rm, _ = state
        counters = m.counters
        counters.nodes_initial = rm.n
        counters.nodes_resident_max = rm.resident_max
        counters.edges = rm.n_edges
        counters.collision_checks += rm.collision_checks
        result.diagnostics = {"k": self.k_for(rm.n)}
        result.artifacts = RoadmapView.of(rm, [], None)
        rm.release()


@dataclass
class _Rebuilds:
    """PRM-Rebuild's mission state: the per-leg roadmap size and the nodes built so far."""

    n: int
    built: int = 0


@dataclass
class PRMRebuildPlanner(PRMPlanner):
    """A fresh uniform PRM for every leg, discarded after it: quantifies the value of reuse."""

    honours_ceiling: ClassVar[bool] = True
    accepts_updates: ClassVar[bool] = False

    name: str = "prm-rebuild"

    def _refusal(self, m: Mission) -> str | None:
        """A leg's roadmap cannot hold its two endpoints."""
        return REASON_CEILING if self.roadmap_size(m.budget) < 2 else None

    def _start(self, m: Mission) -> _Rebuilds:
        """Nothing persists: only the roadmap size."""
        return _Rebuilds(self.roadmap_size(m.budget))

    def _leg(self, m: Mission, state: _Rebuilds, j: int) -> tuple[LegResult, bool]:
        """Build, query and discard one roadmap for leg j."""
        counters = m.counters
        a, b = m.ends(j)
        rm = self.build(m.grid, unique_poses(m.poses[j:j + 2]), state.n, m.rng, m.times)
        state.built += rm.n
        leg = run_leg_query(m.grid, rm, rm.index_of(tuple(a)), rm.index_of(tuple(b)), m.times,
                            counters)
        counters.collision_checks += rm.collision_checks
        counters.nodes_resident_max = max(counters.nodes_resident_max, rm.resident_max)
        counters.edges = rm.n_edges
        rm.release()
        if j == 0:
            counters.nodes_initial = rm.n
        return leg, False

    def _finish(self, m: Mission, state: _Rebuilds, result: MissionResult) -> None:
        """Nodes added = every roadmap after the first; k of an n-node roadmap."""
        m.counters.nodes_added = state.built - m.counters.nodes_initial
        result.diagnostics = {"k": self.k_for(state.n)}
