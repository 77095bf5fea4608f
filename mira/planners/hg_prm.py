"""HG-PRM: a per-query heuristic-guided roadmap (a 2D adaptation; comparators.md section 6).

For every leg (s, t) a fresh graph is built and discarded: heuristic-excess layered sampling,
dynamic per-node k with heuristic-aware candidate ranking, a dynamic-weighted graph A*, up to
R_hg retry rounds that widen the corridor and add nodes, then the common greedy shortcut.
The settings, the sampling layers and the per-query graph are in `mira.planners.hg_graph`;
this module plans one leg on them and holds the planner. LE-HG-PRM (`mira.planners.le_hg_prm`)
reuses this leg pipeline with structure seeds.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from mira.grid.occupancy import OccupancyGrid
from mira.planners.base import (
    REASON_DEADLINE,
    REASON_NO_PATH,
    Counters,
    LegResult,
    MissionResult,
    TimeBreakdown,
    failed_leg,
    past,
)
from mira.planners.geometry.collision import polyline_length
from mira.planners.geometry.shortcut import shortcut_path
from mira.planners.graph.roadmap import RoadmapView
from mira.planners.hg_graph import (
    HGPRMParams,
    LegContext,
    LegGraph,
    dynamic_k,
    heuristic_excess,
    layered_sample,
)
from mira.planners.legwise import LegwisePlanner, Mission

HG_PRM_PROFILES: dict[str, HGPRMParams] = {"default": HGPRMParams()}


# ------------------------------------------------------------------ one leg
@dataclass
class LegSeeds:
    """Extra nodes (and pairs among them, local indices) a variant puts before the samples."""

    cells: np.ndarray
    pairs: np.ndarray
    n_fill: int
    diagnostics: dict[str, float | int | str | bool] = field(default_factory=dict)


SeedFn = Callable[[LegContext], LegSeeds]


@dataclass
class LegOutcome:
    """One planned leg plus the graph sizes the mission counters need."""

    leg: LegResult
    nodes_built: int
    nodes_retry: int
    retries: int
    edges: int
    timed_out: bool
    view: RoadmapView | None = None


class _Interrupted(Exception):
    """The cooperative deadline passed between two phases of a leg."""


def _check(deadline: float) -> None:
    if past(deadline):
        raise _Interrupted


def _connect(graph: LegGraph, ctx: LegContext, sources: np.ndarray, p: HGPRMParams,
             extra: np.ndarray | None = None) -> None:
    """Dynamic kNN for `sources` (and any extra pairs), collision-checked in one batch."""
    k = dynamic_k(heuristic_excess(graph.cells[sources], ctx.s, ctx.t), p)
    pairs = graph.ranked_pairs(sources, k, p)
    if extra is not None and len(extra):
        pairs = np.concatenate([pairs, extra])
    graph.try_pairs(pairs)


@dataclass
class _LegRun:
    """The state of one query while it is planned: its context, graph and retry count."""

    ctx: LegContext
    graph: LegGraph
    p: HGPRMParams
    retries: int = 0
    built: int = 0
    diagnostics: dict[str, float | int | str | bool] = field(default_factory=dict)

    def build(self, rng: np.random.Generator, seeds: LegSeeds | None, deadline: float,
              times: TimeBreakdown) -> None:
        """s, t, any seed nodes, then the layered samples; all connected in one batch."""
        t0 = time.perf_counter()
        graph, ctx = self.graph, self.ctx
        graph.add(np.array([ctx.s, ctx.t], dtype=np.int64))
        extra, n_fill = None, self.p.n_hg
        if seeds is not None:
            ctx.mark(seeds.cells)
            extra = seeds.pairs + graph.n
            graph.add(seeds.cells)
            n_fill = seeds.n_fill
            self.diagnostics.update(seeds.diagnostics)
        graph.add(layered_sample(ctx, n_fill, self.p.beta, self.p.layers, rng)[0])
        self.built = graph.n
        t1 = time.perf_counter()
        times.sampling += t1 - t0
        _check(deadline)
        _connect(graph, ctx, np.arange(graph.n), self.p, extra)
        times.connection += time.perf_counter() - t1

    def search(self, rng: np.random.Generator, deadline: float,
               times: TimeBreakdown) -> tuple[np.ndarray, float, int]:
        """Weighted A*, then retry rounds (beta halved, n_add nodes) until a path or R_hg."""
        beta, expansions = self.p.beta, 0
        while True:
            _check(deadline)
            t0 = time.perf_counter()
            path, length, exp = self.graph.search(self.p.eps_w)
            times.queries += time.perf_counter() - t0
            expansions += int(exp)
            if len(path) or self.retries >= self.p.r_hg:
                return path, float(length), expansions
            _check(deadline)
            beta *= 0.5
            self.retry_round(beta, rng, times)
            self.retries += 1

    def retry_round(self, beta: float, rng: np.random.Generator, times: TimeBreakdown) -> None:
        """Add n_add nodes by the same layers with a wider corridor; connect only the new ones."""
        t0 = time.perf_counter()
        new = self.graph.add(layered_sample(self.ctx, self.p.n_add, beta, self.p.layers, rng)[0])
        t1 = time.perf_counter()
        times.sampling += t1 - t0
        _connect(self.graph, self.ctx, new, self.p)
        times.connection += time.perf_counter() - t1

    def outcome(self, leg: LegResult, timed_out: bool) -> LegOutcome:
        """The leg with this run's graph sizes."""
        g = self.graph
        view = None if timed_out else g.view(self.built)
        return LegOutcome(leg, self.built, g.n - self.built, self.retries, len(g.edges),
                          timed_out, view)

    def leg_diagnostics(self) -> dict[str, float | int | str | bool]:
        """Per-leg diagnostics: graph size, retries, and the variant's own counts."""
        return {"nodes": self.graph.n, "nodes_initial": self.built, "retries": self.retries,
                "edges": len(self.graph.edges), **self.diagnostics}


def plan_leg(grid: OccupancyGrid, s: tuple[int, int], t: tuple[int, int],
             rng: np.random.Generator, p: HGPRMParams, deadline: float, times: TimeBreakdown,
             seed_fn: SeedFn | None = None) -> LegOutcome:
    """Build, search, retry and shortcut one fresh per-query graph (nothing persists)."""
    t_start = time.perf_counter()
    if s == t:
        leg = LegResult(True, np.array([s], dtype=np.int64), 0.0, raw_length=0.0)
        return LegOutcome(leg, 0, 0, 0, 0, False)
    ctx = LegContext.build(grid, s, t, p.boundary_clearance)
    run = _LegRun(ctx, LegGraph(grid, t), p)
    try:
        seeds = seed_fn(ctx) if seed_fn is not None else None
        times.priors += time.perf_counter() - t_start
        _check(deadline)
        run.build(rng, seeds, deadline, times)
        path, length, expansions = run.search(rng, deadline, times)
    except _Interrupted:
        leg = failed_leg(REASON_DEADLINE, time.perf_counter() - t_start, **run.leg_diagnostics())
        leg.collision_checks = run.graph.collision_checks
        return run.outcome(leg, timed_out=True)
    if len(path) == 0:
        leg = failed_leg(REASON_NO_PATH, 0.0, **run.leg_diagnostics())
        leg.collision_checks = run.graph.collision_checks
        leg.search_expansions = expansions
    else:
        t0 = time.perf_counter()
        waypoints, checks = shortcut_path(grid, run.graph.cells[path])
        times.post += time.perf_counter() - t0
        leg = LegResult(True, waypoints, polyline_length(waypoints), raw_length=length,
                        collision_checks=run.graph.collision_checks + checks,
                        search_expansions=expansions, diagnostics=run.leg_diagnostics())
    leg.time_s = time.perf_counter() - t_start
    return run.outcome(leg, timed_out=False)


# ------------------------------------------------------------------ the mission loop
def _tally(counters: Counters, out: LegOutcome, first: bool) -> None:
    """Fold one leg into the mission counters (per-query: nothing carries over)."""
    if first:
        counters.nodes_initial = out.nodes_built
        counters.nodes_added += out.nodes_retry
        out.leg.nodes_added = out.nodes_retry
    else:
        counters.nodes_added += out.nodes_built + out.nodes_retry
        out.leg.nodes_added = out.nodes_built + out.nodes_retry
    counters.nodes_resident_max = max(counters.nodes_resident_max,
                                      out.nodes_built + out.nodes_retry)
    counters.edges = out.edges
    counters.collision_checks += out.leg.collision_checks
    counters.search_expansions += out.leg.search_expansions
    counters.refine_rounds += out.retries


@dataclass
class HGPRMPlanner(LegwisePlanner):
    """HG-PRM, a clearly labelled 2D adaptation of the authors' heuristic-guided PRM.

    Source status: the paper's HG-PRM (its ref7) could not be obtained; this follows the
    public abstract of "A*-PRM" (Wang et al., arXiv:2509.05701) and an unattributed public
    "A*-PRM" file. Adapted for 2D grids [DC]: the Manhattan heuristic excess e(x) drives a
    sampling layer exp(-beta e); a boundary layer (C <= 2) and a uniform layer complete the
    three-layer sampling; k(x) in [3, 12] grows along the corridor and candidates are ranked
    by dist + 0.5 |h(a) - h(b)|; the search is a Pohl-style dynamic-weighted A*; up to three
    retry rounds halve beta and add 100 nodes. A fresh graph per query; ceiling-exempt.
    """

    honours_ceiling: ClassVar[bool] = False
    accepts_updates: ClassVar[bool] = False

    params: HGPRMParams = field(default_factory=HGPRMParams)
    profile: str = "default"
    name: str = "hg-prm"

    @staticmethod
    def for_profile(profile: str) -> HGPRMPlanner:
        """The planner for a named profile (only "default")."""
        return HGPRMPlanner(params=HG_PRM_PROFILES[profile], profile=profile)

    def plan_leg(self, grid: OccupancyGrid, s: tuple[int, int], t: tuple[int, int],
                 rng: np.random.Generator, deadline: float, times: TimeBreakdown) -> LegOutcome:
        """One query on its own heuristic-guided graph."""
        return plan_leg(grid, s, t, rng, self.params, deadline, times)

    def _start(self, m: Mission) -> dict[str, RoadmapView | None]:
        """Nothing persists between legs; only the last graph is kept for figures."""
        return {"view": None}

    def _leg(self, m: Mission, state: dict[str, RoadmapView | None],
             j: int) -> tuple[LegResult, bool]:
        """Leg j on a fresh per-query graph (the ceiling does not apply), tallied."""
        s, t = (tuple(int(v) for v in p) for p in m.ends(j))
        out = self.plan_leg(m.grid, s, t, m.rng, m.deadline, m.times)
        _tally(m.counters, out, first=(j == 0))
        state["view"] = out.view or state["view"]
        return out.leg, out.timed_out

    def _finish(self, m: Mission, state: dict[str, RoadmapView | None],
                result: MissionResult) -> None:
        """Per-query peak and retries; the ignored ceiling (ceiling-exempt)."""
        c, ceiling = m.counters, m.budget.node_ceiling
        result.diagnostics = {"ceiling_exempt": True, "per_query_peak_nodes": c.nodes_resident_max,
                              "retries": c.refine_rounds,
                              "ignored_node_ceiling": -1 if ceiling is None else int(ceiling)}
        result.artifacts = state["view"]
