"""Single-query tree planners: RRT, RRT* and MMD-RRT (spec `comparators.md` sections 8-10).

Each leg grows one tree from q_{j-1}, extracts its path to q_j, runs the common shortcut and
discards the tree: nothing persists between legs and there is no resident-node ceiling (the
budget is ignored). Random numbers come only from the run's generator, drawn in Python one
chunk of `CHUNK` iterations at a time (always a full chunk, so a shorter run's samples are a
prefix of a longer one's); the compiled kernels in `mira.planners.graph.trees` consume them, and the
cooperative deadline is checked between chunks.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from scipy import ndimage

from mira.grid.occupancy import OccupancyGrid
from mira.planners.base import (
    REASON_DEADLINE,
    REASON_ITERATION_LIMIT,
    Counters,
    LegResult,
    MissionResult,
    TimeBreakdown,
    failed_leg,
    past,
)
from mira.planners.geometry.collision import polyline_length
from mira.planners.geometry.shortcut import shortcut_path
from mira.planners.graph.trees import (
    CHECKS,
    FIRST_SOLUTION,
    GOAL,
    ITERATIONS,
    N_CAND,
    REWIRES,
    Tree,
    best_candidate,
    rrt_chunk,
    rrt_star_chunk,
    tree_path,
)
from mira.planners.legwise import LegwisePlanner, Mission

CHUNK = 250
"""Iterations per kernel call (the deadline granularity); divides MMD-RRT's growth period."""


@dataclass(frozen=True)
class RRTParams:
    """RRT defaults (spec section 8)."""

    RANGES: ClassVar[dict] = {"eta": (1e-6, 1e6), "p_goal": (0.0, 1.0), "max_iter": (1, 2**31 - 1)}
    """Declared ranges (mira.planners.parameters; unlisted fields: their type's range)."""

    eta: float = 6.0
    p_goal: float = 0.10
    max_iter: int = 5000


@dataclass(frozen=True)
class RRTStarParams:
    """RRT* defaults (spec section 9); gamma = gamma_factor * sqrt(3 |F| / pi).

    n_iter is calibrated from the spec's 2000 to 8000: at 2000 a pilot on the three
    development layouts (30 eight-target missions) gave a mean A*-reference ratio of 1.024,
    far from the paper's near-optimal 1.0015; 8000 gave 0.996. The "n2000" profile keeps 2000.
    """

    RANGES: ClassVar[dict] = {"eta": (1e-6, 1e6), "p_goal": (0.0, 1.0), "n_iter": (1, 2**31 - 1)}
    """Declared ranges (mira.planners.parameters; unlisted fields: their type's range)."""

    eta: float = 6.0
    p_goal: float = 0.05
    gamma_factor: float = 1.1
    n_iter: int = 8000

    def gamma(self, free_count: int) -> float:
        """The near-radius constant for a map with `free_count` free cells."""
        return self.gamma_factor * math.sqrt(3.0 * free_count / math.pi)


@dataclass(frozen=True)
class MMDRRTParams:
    """MMD-RRT defaults (spec section 10, a 2D adaptation); uniform mode p = 1 - goal - ellipse."""

    RANGES: ClassVar[dict] = {"p_goal": (0.0, 1.0), "p_ellipse": (0.0, 1.0),
        "eta_min": (1e-6, 1e6), "eta_max": (1e-6, 1e6), "growth_every": (1, 2**31 - 1),
        "density_window": (1, 1001), "max_iter": (1, 2**31 - 1)}
    """Declared ranges (mira.planners.parameters; unlisted fields: their type's range)."""

    p_goal: float = 0.15
    p_ellipse: float = 0.35
    ellipse_factor: float = 1.5
    ellipse_growth: float = 1.25
    growth_every: int = 500
    min_ellipse_cells: int = 20
    eta_min: float = 2.0
    eta_max: float = 10.0
    density_window: int = 11
    rho_ref: float = 0.5
    max_iter: int = 5000


@dataclass(frozen=True)
class MapContext:
    """Per-mission precomputation from the map: the free cells and the step map."""

    cells: np.ndarray
    steps: np.ndarray


@dataclass
class _Growth:
    """One leg's grown tree: the raw root-to-goal cells (None if unconnected) and its stats."""

    tree: Tree
    path: np.ndarray | None
    raw_length: float
    timed_out: bool
    diagnostics: dict[str, float | int | str | bool] = field(default_factory=dict)


def free_cells(grid: OccupancyGrid) -> np.ndarray:
    """All free cells (|F|, 2) in row-major order: the uniform sampling population."""
    return np.argwhere(grid.free).astype(np.int64)


def tree_capacity(grid: OccupancyGrid, iterations: int) -> int:
    """Most nodes a leg's tree can hold: one per iteration (+ root and goal), distinct cells."""
    return min(iterations, grid.free_count) + 2


def goal_biased_samples(rng: np.random.Generator, cells: np.ndarray, goal: np.ndarray,
                        p_goal: float) -> np.ndarray:
    """A chunk of samples: the goal with probability p_goal, else a uniform free cell."""
    u = rng.random(CHUNK)
    out = cells[rng.integers(0, len(cells), CHUNK)]
    out[u < p_goal] = goal
    return out


def density_step_map(grid: OccupancyGrid, p: MMDRRTParams) -> np.ndarray:
    """eta per cell from the occupied fraction rho of its window (border counts as occupied)."""
    occupied = (~grid.free).astype(np.float64)
    rho = ndimage.uniform_filter(occupied, size=p.density_window, mode="constant", cval=1.0)
    scale = 1.0 - np.clip(rho / p.rho_ref, 0.0, 1.0)  # uniform_filter rounds to ~1e-16
    return np.ascontiguousarray(p.eta_min + (p.eta_max - p.eta_min) * scale)


class _TreePlanner(LegwisePlanner):
    """The per-leg loop shared by the tree planners; subclasses grow one leg's tree."""

    name = "tree"
    profile = "default"
    honours_ceiling = False
    accepts_updates = False

    def _prepare(self, grid: OccupancyGrid, times: TimeBreakdown) -> MapContext:
        """Per-mission precomputation from the map (nothing that depends on a tree)."""
        return MapContext(free_cells(grid), np.full(grid.shape, 1.0))

    def _grow(self, grid: OccupancyGrid, ctx: MapContext, s: np.ndarray, t: np.ndarray,
              rng: np.random.Generator, deadline: float, times: TimeBreakdown) -> _Growth:
        """Grow one leg's tree from s towards t."""
        raise NotImplementedError

    def _start(self, m: Mission) -> MapContext:
        """The per-mission map context (the budget is ignored: ceiling-exempt)."""
        return self._prepare(m.grid, m.times)

    def _leg(self, m: Mission, state: MapContext, j: int) -> tuple[LegResult, bool]:
        """Grow, extract, shortcut and discard one tree for leg j."""
        s, t = m.ends(j)
        return self._run_leg(m.grid, state, s, t, m.rng, m.deadline, m.times, m.counters)

    def _finish(self, m: Mission, state: MapContext, result: MissionResult) -> None:
        """Total iterations over the legs."""
        iterations = sum(int(leg.diagnostics.get("iterations", 0)) for leg in result.legs)
        result.diagnostics = {"iterations": iterations}

    def _run_leg(self, grid: OccupancyGrid, ctx: MapContext, s: np.ndarray, t: np.ndarray,
                 rng: np.random.Generator, deadline: float, times: TimeBreakdown,
                 counters: Counters) -> tuple[LegResult, bool]:
        """One leg: its result and whether the deadline interrupted it."""
        t0 = time.perf_counter()
        if np.array_equal(s, t):
            return LegResult(True, s.reshape(1, 2).copy(), 0.0, raw_length=0.0,
                             diagnostics={"iterations": 0, "tree_size": 0}), False
        g = self._grow(grid, ctx, s, t, rng, deadline, times)
        tree = g.tree
        tree_checks = int(tree.stats[CHECKS])
        iterations = int(tree.stats[ITERATIONS])
        counters.collision_checks += tree_checks
        counters.search_expansions += iterations
        counters.nodes_added += tree.size
        counters.nodes_resident_max = max(counters.nodes_resident_max, tree.size)
        counters.edges = tree.size - 1
        diag = {"iterations": iterations, "tree_size": tree.size,
                "first_solution_iter": int(tree.stats[FIRST_SOLUTION]), **g.diagnostics}
        if g.timed_out or g.path is None:
            reason = REASON_DEADLINE if g.timed_out else REASON_ITERATION_LIMIT
            leg = failed_leg(reason, time.perf_counter() - t0, **diag)
            leg.collision_checks, leg.search_expansions = tree_checks, iterations
            leg.nodes_added = tree.size
            return leg, g.timed_out
        t1 = time.perf_counter()
        waypoints, checks = shortcut_path(grid, g.path)
        t2 = time.perf_counter()
        times.post += t2 - t1
        counters.collision_checks += checks
        return LegResult(True, waypoints, polyline_length(waypoints), raw_length=g.raw_length,
                         collision_checks=tree_checks + checks, search_expansions=iterations,
                         nodes_added=tree.size, time_s=t2 - t0, diagnostics=diag), False


class _ExtendPlanner(_TreePlanner):
    """Grow-until-connected planners (RRT, MMD-RRT): a step map and a sampler per leg."""

    def _max_iter(self) -> int:
        """Iteration limit per leg."""
        raise NotImplementedError

    def _sampler(self, ctx: MapContext, s: np.ndarray, t: np.ndarray):
        """A function (rng, iteration, count) -> CHUNK samples for this leg."""
        raise NotImplementedError

    def _grow(self, grid: OccupancyGrid, ctx: MapContext, s: np.ndarray, t: np.ndarray,
              rng: np.random.Generator, deadline: float, times: TimeBreakdown) -> _Growth:
        """Extend a tree chunk by chunk until the goal joins it or the iterations run out."""
        max_iter = self._max_iter()
        tree = Tree.rooted(grid.shape, tree_capacity(grid, max_iter), (int(s[0]), int(s[1])))
        sample = self._sampler(ctx, s, t)
        it, found = 0, False
        while it < max_iter and not found:
            if past(deadline):
                return _Growth(tree, None, math.nan, True)
            ta = time.perf_counter()
            samples = sample(rng, it)[: min(CHUNK, max_iter - it)]
            tb = time.perf_counter()
            found = rrt_chunk(grid.free, tree.nodes, tree.parent, tree.cost, tree.slot,
                              ctx.steps, samples, int(t[0]), int(t[1]), tree.stats)
            times.sampling += tb - ta
            times.connection += time.perf_counter() - tb
            it = int(tree.stats[ITERATIONS])
        if not found:
            return _Growth(tree, None, math.nan, False)
        ta = time.perf_counter()
        goal = int(tree.stats[GOAL])
        path = tree_path(tree.nodes, tree.parent, goal)
        times.queries += time.perf_counter() - ta
        return _Growth(tree, path, float(tree.cost[goal]), False)


class RRTPlanner(_ExtendPlanner):
    """RRT (LaValle 1998) on cells, one tree per leg.

    Adapted from the source to the grid: samples and nodes are free cells, steering rounds to a
    cell and rejects cells already in the tree, the goal is connected when within eta with a
    free segment. Nearest is exact brute force (the spec's KD-tree schedule gives the same
    answer, bar ties).
    """

    name = "rrt"
    profile = "default"
    honours_ceiling = False
    accepts_updates = False

    def __init__(self, params: RRTParams | None = None) -> None:
        self.params = params if params is not None else RRTParams()

    def _prepare(self, grid: OccupancyGrid, times: TimeBreakdown) -> MapContext:
        """Free cells and the constant step map."""
        return MapContext(free_cells(grid), np.full(grid.shape, float(self.params.eta)))

    def _max_iter(self) -> int:
        """max_iter per leg."""
        return self.params.max_iter

    def _sampler(self, ctx: MapContext, s: np.ndarray, t: np.ndarray):
        """Goal-biased uniform sampling."""
        cells, p_goal = ctx.cells, self.params.p_goal
        return lambda rng, it: goal_biased_samples(rng, cells, t, p_goal)


class MMDRRTPlanner(_ExtendPlanner):
    """MMD-RRT, a 2D adaptation of the robotic-arm planner (Meas. Sci. Technol. 2025).

    Only the idea is from the source (multi-mode sampling, steps adapted to the local obstacle
    density); the method itself is the spec's design: per iteration the goal (0.15), a uniform
    free cell in the s-t ellipse of major axis 1.5|s-t| growing x1.25 every 500 iterations
    without success (uniform when it holds < 20 free cells) (0.35), or a uniform free cell
    (0.50); step and goal radius eta(x_near) in [2, 10] from the 11x11 occupied fraction.
    No rewiring.
    """

    name = "mmd-rrt"
    profile = "default"
    honours_ceiling = False
    accepts_updates = False

    def __init__(self, params: MMDRRTParams | None = None) -> None:
        self.params = params if params is not None else MMDRRTParams()

    def _prepare(self, grid: OccupancyGrid, times: TimeBreakdown) -> MapContext:
        """Free cells and the density-adaptive step map (timed as priors)."""
        t0 = time.perf_counter()
        ctx = MapContext(free_cells(grid), density_step_map(grid, self.params))
        times.priors += time.perf_counter() - t0
        return ctx

    def _max_iter(self) -> int:
        """max_iter per leg."""
        return self.params.max_iter

    def _sampler(self, ctx: MapContext, s: np.ndarray, t: np.ndarray):
        """Goal / ellipse / uniform mode sampling for the leg s -> t."""
        p, cells = self.params, ctx.cells
        focal = np.hypot(*(cells - s).T) + np.hypot(*(cells - t).T)
        c0 = p.ellipse_factor * float(np.hypot(*(t - s)))
        levels: dict[int, np.ndarray] = {}

        def sample(rng: np.random.Generator, it: int) -> np.ndarray:
            level = it // p.growth_every
            if level not in levels:
                levels[level] = cells[focal <= c0 * p.ellipse_growth ** level]
            ellipse = levels[level]
            u = rng.random(CHUNK)
            out = cells[rng.integers(0, len(cells), CHUNK)]
            if len(ellipse) >= p.min_ellipse_cells:
                pick = rng.integers(0, len(ellipse), CHUNK)
                guided = (u >= p.p_goal) & (u < p.p_goal + p.p_ellipse)
                out[guided] = ellipse[pick[guided]]
            out[u < p.p_goal] = t
            return out

        return sample

    def _grow(self, grid: OccupancyGrid, ctx: MapContext, s: np.ndarray, t: np.ndarray,
              rng: np.random.Generator, deadline: float, times: TimeBreakdown) -> _Growth:
        """As RRT; the ellipse level is constant within a chunk (CHUNK divides the period)."""
        if self.params.growth_every % CHUNK:
            raise ValueError(f"growth_every must be a multiple of {CHUNK}")
        return super()._grow(grid, ctx, s, t, rng, deadline, times)


class RRTStarPlanner(_TreePlanner):
    """RRT* (Karaman & Frazzoli 2011) on cells, anytime: always n_iter iterations per leg.

    Adapted to the grid as RRT is; the near radius is r_n = min(gamma sqrt(ln n / n), eta) with
    gamma = 1.1 sqrt(3|F|/pi); the goal is never connected as a target, instead every node
    within eta of it with a free segment is a candidate and the cheapest one (by its final,
    rewired cost) gives the path.
    """

    name = "rrt-star"
    profile = "default"
    honours_ceiling = False
    accepts_updates = False

    def __init__(self, params: RRTStarParams | None = None) -> None:
        self.params = params if params is not None else RRTStarParams()

    def _grow(self, grid: OccupancyGrid, ctx: MapContext, s: np.ndarray, t: np.ndarray,
              rng: np.random.Generator, deadline: float, times: TimeBreakdown) -> _Growth:
        """Run exactly n_iter iterations, then extract the best candidate's path."""
        p = self.params
        tree = Tree.rooted(grid.shape, tree_capacity(grid, p.n_iter), (int(s[0]), int(s[1])))
        gamma = p.gamma(grid.free_count)
        gr, gc = int(t[0]), int(t[1])
        it = 0
        while it < p.n_iter:
            if past(deadline):
                return _Growth(tree, None, math.nan, True, {"rewires": int(tree.stats[REWIRES])})
            ta = time.perf_counter()
            samples = goal_biased_samples(rng, ctx.cells, t, p.p_goal)[: p.n_iter - it]
            tb = time.perf_counter()
            rrt_star_chunk(grid.free, tree.nodes, tree.parent, tree.cost, tree.child,
                           tree.sibling, tree.slot, tree.cand, samples, gr, gc,
                           float(p.eta), gamma, tree.stats)
            times.sampling += tb - ta
            times.connection += time.perf_counter() - tb
            it = int(tree.stats[ITERATIONS])
        ta = time.perf_counter()
        n_cand = int(tree.stats[N_CAND])
        best, cost = best_candidate(tree.nodes, tree.cost, tree.cand, n_cand, gr, gc)
        diag = {"rewires": int(tree.stats[REWIRES]), "candidates": n_cand}
        if best < 0:
            return _Growth(tree, None, math.nan, False, diag)
        path = tree_path(tree.nodes, tree.parent, best)
        if not np.array_equal(path[-1], t):
            path = np.vstack([path, t.reshape(1, 2)])
        times.queries += time.perf_counter() - ta
        return _Growth(tree, path, float(cost), False, diag)
