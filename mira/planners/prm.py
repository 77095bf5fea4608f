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

import numpy as np

from mira.grid.occupancy import OccupancyGrid
from mira.planners.base import (
    REASON_CEILING,
    REASON_NO_PATH,
    STATUS_FAILED,
    Budget,
    Counters,
    LegResult,
    MissionResult,
    TimeBreakdown,
    failed_leg,
    mission_status,
    past,
    run_legs,
)
from mira.planners.geometry.collision import polyline_length
from mira.planners.geometry.shortcut import shortcut_path
from mira.planners.graph.roadmap import Roadmap, RoadmapView

DEV_NODES = 420
"""Roadmap size without a ceiling (the development default; Exp.5's full rebuild has 420)."""


def prm_star_k(n: int, dim: int = 2) -> int:
    """k-nearest PRM* neighbour count: ceil(e (1 + 1/d) ln n)."""
    return int(math.ceil(math.e * (1.0 + 1.0 / dim) * math.log(max(n, 2))))


def unique_poses(poses: np.ndarray) -> np.ndarray:
    """Distinct poses in first-visit order (the reserved roadmap nodes)."""
    poses = np.asarray(poses, dtype=np.int64).reshape(-1, 2)
    _, first = np.unique(poses, axis=0, return_index=True)
    return poses[np.sort(first)]


def sample_uniform(grid: OccupancyGrid, reserved: np.ndarray, count: int,
                   rng: np.random.Generator) -> np.ndarray:
    """`count` distinct free cells outside `reserved`, uniformly without replacement."""
    if count <= 0:
        return np.empty((0, 2), dtype=np.int64)
    mask = grid.free.copy()
    mask[reserved[:, 0], reserved[:, 1]] = False
    flat = np.flatnonzero(mask)
    count = min(count, len(flat))
    pick = flat[rng.choice(len(flat), size=count, replace=False)]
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
class PRMPlanner:
    """Uniform PRM with a fixed k (`k=None`: PRM*'s k from the roadmap size)."""

    name: str = "prm"
    profile: str = "default"
    k: int | None = 10
    n_nodes: int = DEV_NODES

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
        rm = Roadmap(grid, capacity=len(cells))
        rm.add_nodes(cells)
        t1 = time.perf_counter()
        rm.connect_all(self.k_for(rm.n))
        times.sampling += t1 - t0
        times.connection += time.perf_counter() - t1
        return rm

    def plan_mission(self, grid: OccupancyGrid, poses: np.ndarray, rng: np.random.Generator,
                     budget: Budget, deadline: float) -> MissionResult:
        """Build one roadmap, then answer every leg from it."""
        poses = np.asarray(poses, dtype=np.int64).reshape(-1, 2)
        reserved = unique_poses(poses)
        n = self.roadmap_size(budget)
        counters, times = Counters(), TimeBreakdown()
        if len(reserved) > n:
            return MissionResult(STATUS_FAILED, REASON_CEILING, [], counters, times)
        rm = self.build(grid, reserved, n, rng, times)
        index = {tuple(c): i for i, c in enumerate(reserved.tolist())}
        legs, timed_out = run_legs(len(poses) - 1, deadline, lambda j: (run_leg_query(
            grid, rm, index[tuple(poses[j].tolist())], index[tuple(poses[j + 1].tolist())],
            times, counters), False))
        counters.nodes_initial = rm.n
        counters.nodes_resident_max = rm.resident_max
        counters.edges = rm.n_edges
        counters.collision_checks += rm.collision_checks
        status, reason = mission_status(legs, len(poses) - 1, timed_out)
        return MissionResult(status, reason, legs, counters, times,
                             diagnostics={"k": self.k_for(rm.n)},
                             artifacts=RoadmapView.of(rm, [], None))


@dataclass
class PRMRebuildPlanner(PRMPlanner):
    """A fresh uniform PRM for every leg, discarded after it: quantifies the value of reuse."""

    name: str = "prm-rebuild"

    def plan_mission(self, grid: OccupancyGrid, poses: np.ndarray, rng: np.random.Generator,
                     budget: Budget, deadline: float) -> MissionResult:
        """Build, query and discard one roadmap per leg."""
        poses = np.asarray(poses, dtype=np.int64).reshape(-1, 2)
        n = self.roadmap_size(budget)
        counters, times = Counters(), TimeBreakdown()
        if n < 2:
            return MissionResult(STATUS_FAILED, REASON_CEILING, [], counters, times)
        legs: list[LegResult] = []
        timed_out = False
        built = 0
        for j in range(len(poses) - 1):
            if past(deadline):
                timed_out = True
                break
            reserved = unique_poses(poses[j:j + 2])
            rm = self.build(grid, reserved, n, rng, times)
            built += rm.n
            s = rm.index_of(tuple(poses[j]))
            t = rm.index_of(tuple(poses[j + 1]))
            legs.append(run_leg_query(grid, rm, s, t, times, counters))
            counters.collision_checks += rm.collision_checks
            counters.nodes_resident_max = max(counters.nodes_resident_max, rm.resident_max)
            counters.edges = rm.n_edges
            if j == 0:
                counters.nodes_initial = rm.n
        counters.nodes_added = built - counters.nodes_initial
        status, reason = mission_status(legs, len(poses) - 1, timed_out)
        return MissionResult(status, reason, legs, counters, times,
                             diagnostics={"k": self.k_for(n)})
