"""OMPL's planners under MIRA's protocol (PRM, PRM*, RRT-Connect, RRT*, BIT*); see docs/ompl.md.

Geometry is MIRA's: a state is a point of the 2-D RealVectorStateSpace
[-0.5, H - 0.5] x [-0.5, W - 0.5] (cell-centred: cell (r, c) is the square of side 1 around
(r, c)); `cell_of(state)` is the cell containing it (round half up). A state is valid when its
cell is free, and a motion between two states is valid when the *exact* segment test our
planners use (`mira.planners.geometry.collision.segment_free`) passes between their cells. So
every edge OMPL accepts is, snapped to cells, a segment MIRA's own planners would accept:
the delivered path is the solution path snapped to its cells (consecutive duplicates
dropped), re-checked with the same test (a failure there fails the leg honestly; it cannot
happen by construction), then the common greedy shortcut, then the independent validator
(the evaluation's, not ours).

PRM and PRM* keep one roadmap for the whole mission (`clearQuery()` between legs). OMPL's
`PRM.solve` runs a second, solution-checking thread that evaluates the termination condition,
and a Python termination condition there deadlocks (the bindings keep the GIL during solve),
so the adapter drives the roadmap itself: it grows it with `growRoadmapPtc` (single-threaded,
a Python condition on time and `milestoneCount()`, so a node ceiling binds exactly; samples are
free cell centres in a seeded order) and asks `solve` only to query it, with growth frozen
(the sampler draws nothing, only the leg's exact start and goal states are valid) and a short
timed condition; whether start and goal connect comes from a union-find over the motions the
validator accepted, so it does not depend on thread timing. The tree planners get a fresh
planner per leg and a timed condition. OMPL's random generator is global: every mission seeds
it from `rng` before it creates anything random.
"""

from __future__ import annotations

import math
import time
import weakref
from dataclasses import dataclass, field
from importlib import metadata
from typing import Any, ClassVar

import numpy as np

from mira.grid.occupancy import OccupancyGrid
from mira.planners.base import (
    REASON_CEILING,
    REASON_CEILING_EXHAUSTED,
    REASON_DEADLINE,
    REASON_NO_PATH,
    LegResult,
    MissionResult,
    failed_leg,
    past,
)
from mira.planners.geometry.collision import polyline_length, segment_free
from mira.planners.geometry.shortcut import shortcut_path
from mira.planners.legwise import LegwisePlanner, Mission

INSTALL_HINT = "install the extra with `pip install 'mira[ompl]'`"
"""What to do when the `ompl` package is missing (part of the ImportError's message)."""


def import_ompl() -> tuple[Any, Any, Any]:
    """OMPL's `base`, `geometric` and `util` modules; ImportError naming the extra if absent."""
    try:
        from ompl import base, geometric, util
    except ImportError as exc:
        raise ImportError(f"the OMPL planners need the 'ompl' package (PyPI ompl==2.0.1), which "
                          f"cannot be imported ({exc}); {INSTALL_HINT}") from exc
    return base, geometric, util


ob, og, ou = import_ompl()
ou.setLogLevel(ou.LOG_NONE)

try:
    OMPL_VERSION = metadata.version("ompl")
except metadata.PackageNotFoundError:  # pragma: no cover - an unpackaged build of the bindings
    OMPL_VERSION = "unknown"

ADAPTER_VERSION = "1"
"""Bumped when the adapter's behaviour changes (part of `plugin_version`, hence the run keys)."""
PLUGIN_VERSION = f"ompl {OMPL_VERSION}; adapter {ADAPTER_VERSION}"

FROZEN_NAP_S = 1e-4
"""How long PRM's frozen sampler sleeps per call during a query (so OMPL's solution-checking
thread gets the core instead of a spinning sampler)."""

POSE_MILESTONES_PER_LEG = 2
"""OMPL's PRM adds the leg's start and goal as new milestones on every query."""


def cell_of(state) -> tuple[int, int]:
    """The cell containing a state (cell-centred coordinates, round half up)."""
    return math.floor(state[0] + 0.5), math.floor(state[1] + 0.5)


def ompl_seed(rng: np.random.Generator) -> int:
    """A non-zero 31-bit seed for OMPL's global generator, drawn from the run's generator."""
    return int(rng.integers(1, 2**31 - 1))


class _SegmentValidator(ob.MotionValidator):
    """Motion validity = MIRA's exact segment test between the two states' cells."""

    def __init__(self, si, geometry: CellGeometry) -> None:
        super().__init__(si)
        self._geometry = weakref.proxy(geometry)  # OMPL holds this object: no cycle

    def checkMotion(self, s1, s2) -> bool:  # noqa: N802 (OMPL's name)
        g = self._geometry
        g.checks += 1
        r0, c0 = cell_of(s1)
        r1, c1 = cell_of(s2)
        ok = bool(segment_free(g.free, r0, c0, r1, c1))
        if ok and g.parent is not None:
            g.unite(r0 * g.width + c0, r1 * g.width + c1)
        return ok


class _CellSampler(ob.ValidStateSampler):
    """PRM's valid-state sampler: the free cells' centres in one seeded random order, each
    once (uniform without replacement, as our PRM draws them); nothing while frozen."""

    def __init__(self, si, geometry: CellGeometry) -> None:
        super().__init__(si)
        self._geometry = weakref.proxy(geometry)  # OMPL holds this object: no cycle

    def sample(self, state) -> bool:
        g = self._geometry
        if g.frozen is not None:
            time.sleep(FROZEN_NAP_S)  # yield the core to OMPL's solution-checking thread
            return False
        if g.order is None or g.drawn >= len(g.order):
            return False
        r, c = g.order[g.drawn]
        g.drawn += 1
        state[0] = float(r)
        state[1] = float(c)
        return True

    def sampleNear(self, state, near, distance) -> bool:  # noqa: N802 (OMPL's name)
        return self.sample(state)


class CellGeometry:
    """The grid as an OMPL space: bounds, a free-cell validity checker and our segment test.

    `frozen` (a set of exact (row, col) float states, or None) makes every other state
    invalid: the PRM driver sets it while OMPL's `solve` only queries the roadmap.
    """

    def __init__(self, grid: OccupancyGrid) -> None:
        self.free = grid.free
        self.height, self.width = grid.shape
        self.checks = 0
        self.frozen: set[tuple[float, float]] | None = None
        self.order: list[tuple[int, int]] | None = None
        self.drawn = 0
        self._samplers: list[_CellSampler] = []
        self.parent: list[int] | None = None
        self.space = ob.RealVectorStateSpace(2)
        bounds = ob.RealVectorBounds(2)
        bounds.setLow(0, -0.5)
        bounds.setHigh(0, self.height - 0.5)
        bounds.setLow(1, -0.5)
        bounds.setHigh(1, self.width - 0.5)
        self.space.setBounds(bounds)
        self.si = ob.SpaceInformation(self.space)
        this = weakref.proxy(self)  # callbacks OMPL holds must not keep the geometry alive
        self.si.setStateValidityChecker(lambda state: this.is_valid(state))
        self.validator = _SegmentValidator(self.si, self)  # keep the Python object alive
        self.si.setMotionValidator(self.validator)
        self.si.setup()

    def sample_cells(self, rng: np.random.Generator) -> None:
        """Make OMPL's valid-state samplers (PRM's) draw cell centres: every free cell once,
        in an order drawn from `rng`."""
        cells = np.argwhere(self.free)
        self.order = [tuple(c) for c in cells[rng.permutation(len(cells))].tolist()]
        self.drawn = 0

        ref = weakref.ref(self)  # OMPL holds the allocator: it must not keep the geometry alive

        def allocate(si) -> _CellSampler:
            geometry = ref()
            sampler = _CellSampler(si, geometry)
            geometry._samplers.append(sampler)
            return sampler

        self.si.setValidStateSamplerAllocator(allocate)

    def track_components(self) -> None:
        """Keep a union-find over cells of every motion found valid (PRM adds an edge for each
        valid motion its `addMilestone` checks): `connected` then says, without OMPL's
        timing-dependent solution thread, whether a query must succeed."""
        self.parent = list(range(self.height * self.width))

    def _root(self, i: int) -> int:
        parent = self.parent
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    def unite(self, i: int, j: int) -> None:
        """Join the components of flat cells i and j."""
        ri, rj = self._root(i), self._root(j)
        if ri != rj:
            self.parent[max(ri, rj)] = min(ri, rj)

    def connected(self, a: np.ndarray, b: np.ndarray) -> bool:
        """True when valid motions join the cells a and b."""
        w = self.width
        return self._root(int(a[0]) * w + int(a[1])) == self._root(int(b[0]) * w + int(b[1]))

    def is_valid(self, state) -> bool:
        """The state's cell is on the grid and free (and, while frozen, it is a frozen state)."""
        if self.frozen is not None and (state[0], state[1]) not in self.frozen:
            return False
        r, c = cell_of(state)
        return 0 <= r < self.height and 0 <= c < self.width and bool(self.free[r, c])

    def state(self, cell: np.ndarray):
        """A state at the centre of `cell`."""
        s = self.space.allocState()
        s[0] = float(cell[0])
        s[1] = float(cell[1])
        return s

    def problem(self, a: np.ndarray, b: np.ndarray, threshold: float = 0.25):
        """A problem definition from cell a to cell b (goal within `threshold` < 0.5: its cell)."""
        pdef = ob.ProblemDefinition(self.si)
        pdef.setStartAndGoalStates(self.state(a), self.state(b), threshold)
        return pdef

    def snapped_path(self, pdef) -> np.ndarray:
        """The exact solution path of `pdef` as cells, consecutive duplicates dropped."""
        path = pdef.getSolutionPath()
        cells = np.array([cell_of(path.getState(i)) for i in range(path.getStateCount())],
                         dtype=np.int64).reshape(-1, 2)
        if len(cells) > 1:
            keep = np.ones(len(cells), dtype=bool)
            keep[1:] = np.any(cells[1:] != cells[:-1], axis=1)
            cells = cells[keep]
        return cells


def deliver(geometry: CellGeometry, m: Mission, cells: np.ndarray, j: int, t0: float,
            diagnostics: dict) -> LegResult:
    """Re-check the snapped solution (`CellGeometry.snapped_path`) with the exact test and
    the leg's poses, then shortcut it."""
    a, b = m.ends(j)
    t1 = time.perf_counter()
    raw = polyline_length(cells)
    checks = max(len(cells) - 1, 0)
    ok = (len(cells) >= 1 and np.array_equal(cells[0], a) and np.array_equal(cells[-1], b)
          and all(segment_free(geometry.free, *cells[i], *cells[i + 1])
                  for i in range(len(cells) - 1)))
    m.counters.collision_checks += checks
    if not ok:
        m.times.post += time.perf_counter() - t1
        leg = failed_leg(REASON_NO_PATH, time.perf_counter() - t0, snap_invalid=True,
                         **diagnostics)
        leg.collision_checks = checks
        return leg
    waypoints, sc = shortcut_path(m.grid, cells)
    t2 = time.perf_counter()
    m.times.post += t2 - t1
    m.counters.collision_checks += sc
    return LegResult(True, waypoints, polyline_length(waypoints), raw_length=raw,
                     collision_checks=checks + sc, time_s=t2 - t0,
                     diagnostics={"raw_waypoints": len(cells), **diagnostics})


def trivial_leg(a: np.ndarray) -> LegResult:
    """A leg whose start is its goal: the one-waypoint path, no OMPL call."""
    return LegResult(True, a.reshape(1, 2).copy(), 0.0, raw_length=0.0)


# ------------------------------------------------------------------------------- PRM, PRM*


@dataclass
class _Roadmap:
    """A mission's persistent OMPL roadmap, its geometry and its growth record."""

    geometry: CellGeometry
    planner: Any
    after_first_leg: int = 0
    queries: int = 0
    retries: int = 0
    grown: int = 0


@dataclass
class OmplPRM(LegwisePlanner):
    """OMPL's PRM (k nearest), one persistent roadmap for the whole mission (clearQuery).

    Per leg the roadmap grows by `batch` milestones at a time (cell centres, uniform without
    replacement) until start and goal connect, within `time_per_leg_s` and the mission
    deadline; under a node ceiling it holds at most `node_ceiling` milestones, counting the
    start and goal milestones OMPL adds per query.
    """

    honours_ceiling: ClassVar[bool] = True
    accepts_updates: ClassVar[bool] = False
    description: ClassVar[str] = ("OMPL PRM (k = 10 nearest), one persistent roadmap per "
                                  "mission (clearQuery between legs), our exact segment test.")
    plugin_version: ClassVar[str] = PLUGIN_VERSION
    star: ClassVar[bool] = False

    name: str = "ompl-prm"
    profile: str = "default"
    k: int = 10
    """Nearest neighbours per milestone (OMPL's default; PRM* ignores it: k = k* log n)."""
    batch: int = 16
    """Milestones added between two connectivity checks."""
    time_per_leg_s: float = 1.0
    """Growth budget per leg (PRM stops earlier, once start and goal connect)."""
    first_query_s: float = 0.002
    """Time limit of a leg's first query (it adds the start and goal milestones)."""
    query_s: float = 0.05
    """Time limit of a query of a roadmap known to connect start and goal (OMPL's PRM
    returns at its first solution check; PRM* checks until the limit)."""
    query_retries: int = 3
    """Queries (each twice as long) before a leg whose roadmap connects its start and goal
    but whose OMPL query found nothing fails (OMPL's check runs in a thread the scheduler
    may delay)."""

    def _limit(self, m: Mission, j: int) -> int | None:
        """The milestones leg j may grow to: the ceiling less the pose milestones of the
        later legs (None without a ceiling)."""
        n = m.budget.node_ceiling
        if n is None:
            return None
        return n - POSE_MILESTONES_PER_LEG * (m.n_legs - 1 - j)

    def _refusal(self, m: Mission) -> str | None:
        """The ceiling cannot hold the start and goal milestones of every leg."""
        n = m.budget.node_ceiling
        return REASON_CEILING if n is not None and n < POSE_MILESTONES_PER_LEG * m.n_legs \
            else None

    def _start(self, m: Mission) -> _Roadmap:
        """Seed OMPL, then build the space and one (empty) roadmap planner for the mission."""
        ou.RNG.setSeed(ompl_seed(m.rng))
        geometry = CellGeometry(m.grid)
        geometry.sample_cells(m.rng)
        geometry.track_components()
        planner = og.PRM(geometry.si, self.star)
        if not self.star:
            planner.setMaxNearestNeighbors(int(self.k))
        return _Roadmap(geometry, planner)

    def _query(self, rm: _Roadmap, pdef, a: np.ndarray, b: np.ndarray, m: Mission,
               seconds: float) -> bool:
        """One OMPL solve with growth frozen: adds the leg's start and goal milestones (first
        call only) and searches the roadmap; True on an exact solution."""
        t0 = time.perf_counter()
        seconds = min(seconds, m.deadline - t0)
        rm.geometry.frozen = {(float(a[0]), float(a[1])), (float(b[0]), float(b[1]))}
        try:
            pdef.clearSolutionPaths()
            rm.planner.solve(ob.timedPlannerTerminationCondition(max(seconds, 1e-4)))
        finally:
            rm.geometry.frozen = None
        rm.queries += 1
        m.times.queries += time.perf_counter() - t0
        return bool(pdef.hasExactSolution())

    def _answer(self, rm: _Roadmap, pdef, a: np.ndarray, b: np.ndarray, m: Mission) -> bool:
        """Query a roadmap that connects a and b, retrying (longer) when OMPL's solution
        thread did not report in time."""
        seconds = float(self.query_s)
        for _ in range(max(int(self.query_retries), 1)):
            if self._query(rm, pdef, a, b, m, seconds):
                return True
            if past(m.deadline):
                return False
            rm.retries += 1
            seconds *= 2
        return False

    def _grow(self, rm: _Roadmap, target: int, until: float, m: Mission) -> None:
        """Add milestones until `target` of them or `until` (single-threaded growth)."""
        t0 = time.perf_counter()
        planner = rm.planner
        before = planner.milestoneCount()
        ptc = ob.PlannerTerminationCondition(
            lambda: time.perf_counter() >= until or planner.milestoneCount() >= target)
        planner.growRoadmapPtc(ptc)
        rm.grown += planner.milestoneCount() - before
        m.times.sampling += time.perf_counter() - t0

    def _leg(self, m: Mission, rm: _Roadmap, j: int) -> tuple[LegResult, bool]:
        """Leg j: a first query adds the start and goal milestones; then grow in batches
        until they connect (PRM) or until the leg's time or milestone limit is spent (PRM*),
        and query the connected roadmap (connectivity from the union-find, not OMPL's
        solution thread)."""
        t0 = time.perf_counter()
        a, b = m.ends(j)
        if np.array_equal(a, b):
            return trivial_leg(a), False
        until = min(m.deadline, t0 + float(self.time_per_leg_s))
        limit = self._limit(m, j)
        planner = rm.planner
        pdef = rm.geometry.problem(a, b)
        planner.setProblemDefinition(pdef)  # clearQuery(): the roadmap stays
        if j == 0:
            planner.setup()
        checks0 = rm.geometry.checks
        g = rm.geometry
        found = self._query(rm, pdef, a, b, m, self.first_query_s)  # adds start and goal
        connected = found or g.connected(a, b)
        grew = False
        while time.perf_counter() < until and (limit is None or planner.milestoneCount() < limit):
            if connected and not self.star:
                break
            target = planner.milestoneCount() + (int(self.batch) if not connected else 1 << 30)
            if limit is not None:
                target = min(target, limit)
            self._grow(rm, target, until, m)
            grew = True
            connected = connected or g.connected(a, b)
        if connected and (grew or not found):
            found = self._answer(rm, pdef, a, b, m)
        checks = rm.geometry.checks - checks0
        m.counters.collision_checks += checks
        if j == 0:
            rm.after_first_leg = planner.milestoneCount()
        diag = {"milestones": int(planner.milestoneCount())}
        if not found:
            timed_out = past(m.deadline)
            at_limit = limit is not None and planner.milestoneCount() >= limit
            reason = REASON_DEADLINE if timed_out else (
                REASON_CEILING_EXHAUSTED if at_limit else REASON_NO_PATH)
            leg = failed_leg(reason, time.perf_counter() - t0, **diag)
            leg.collision_checks = checks
            return leg, timed_out
        leg = deliver(rm.geometry, m, rm.geometry.snapped_path(pdef), j, t0, diag)
        leg.collision_checks += checks
        return leg, False

    def _finish(self, m: Mission, rm: _Roadmap, result: MissionResult) -> None:
        """Milestones (resident = final, OMPL never deletes), edges, queries."""
        n = int(rm.planner.milestoneCount())
        c = m.counters
        c.nodes_initial = rm.after_first_leg or n
        c.nodes_added = n - c.nodes_initial
        c.nodes_resident_max = n
        c.edges = int(rm.planner.edgeCount())
        result.diagnostics = {"queries": rm.queries, "query_retries": rm.retries,
                              "grown": rm.grown,
                              "k": int(self.k) if not self.star else -1,
                              "ompl": OMPL_VERSION}


@dataclass
class OmplPRMstar(OmplPRM):
    """OMPL's PRM* (k = k_PRM* log n), persistent; grows for `time_per_leg_s` per leg (or to
    the ceiling), then answers with the best path of the grown roadmap."""

    honours_ceiling: ClassVar[bool] = True
    accepts_updates: ClassVar[bool] = False
    reproducible: ClassVar[bool] = False
    """Time-limited by design: how far it grows depends on the machine (docs/ompl.md)."""
    description: ClassVar[str] = ("OMPL PRM* (k* log n nearest), persistent roadmap, grows "
                                  "0.05 s per leg or to the node ceiling, then queries.")
    plugin_version: ClassVar[str] = PLUGIN_VERSION
    star: ClassVar[bool] = True

    name: str = "ompl-prm-star"
    time_per_leg_s: float = 0.05
    query_s: float = 0.005


# ------------------------------------------------------------------------------- trees


@dataclass
class _Trees:
    """A mission's geometry and tree sizes (a fresh planner per leg)."""

    geometry: CellGeometry
    vertices: list[int] = field(default_factory=list)


class _OmplTree(LegwisePlanner):
    """A fresh OMPL tree planner per leg, solved with a timed termination condition."""

    honours_ceiling: ClassVar[bool] = False
    accepts_updates: ClassVar[bool] = False
    plugin_version: ClassVar[str] = PLUGIN_VERSION

    name: str
    profile: str
    time_per_leg_s: float

    def _make(self, si) -> Any:
        """A configured planner for one leg."""
        raise NotImplementedError

    def _start(self, m: Mission) -> _Trees:
        """Seed OMPL's generator, then build the space (the budget is ignored)."""
        ou.RNG.setSeed(ompl_seed(m.rng))
        return _Trees(CellGeometry(m.grid))

    def _leg(self, m: Mission, st: _Trees, j: int) -> tuple[LegResult, bool]:
        """Grow one tree from q_{j-1} for min(time_per_leg_s, time left), deliver, discard."""
        t0 = time.perf_counter()
        a, b = m.ends(j)
        if np.array_equal(a, b):
            return trivial_leg(a), False
        g = st.geometry
        seconds = min(float(self.time_per_leg_s), m.deadline - t0)
        deadline_binds = float(self.time_per_leg_s) >= m.deadline - t0
        planner = self._make(g.si)
        step = float(getattr(self, "range", 0.0))
        if step > 0:
            planner.setRange(step)
        pdef = g.problem(a, b)
        planner.setProblemDefinition(pdef)
        planner.setup()
        checks0 = g.checks
        t1 = time.perf_counter()
        planner.solve(ob.timedPlannerTerminationCondition(max(seconds, 1e-4)))
        m.times.connection += time.perf_counter() - t1
        checks = g.checks - checks0
        m.counters.collision_checks += checks
        data = ob.PlannerData(g.si)
        planner.getPlannerData(data)
        vertices = int(data.numVertices())
        st.vertices.append(vertices)
        m.counters.nodes_added += vertices
        m.counters.nodes_resident_max = max(m.counters.nodes_resident_max, vertices)
        m.counters.edges = int(data.numEdges())
        del data
        diag = {"tree_size": vertices}
        solved = bool(pdef.hasExactSolution())
        cells = g.snapped_path(pdef) if solved else None
        planner.clear()  # drop the tree now (BIT*'s internal references outlive it otherwise)
        if not solved:
            timed_out = deadline_binds and past(m.deadline)
            leg = failed_leg(REASON_DEADLINE if timed_out else REASON_NO_PATH,
                             time.perf_counter() - t0, **diag)
            leg.collision_checks, leg.nodes_added = checks, vertices
            return leg, timed_out
        leg = deliver(g, m, cells, j, t0, diag)
        leg.collision_checks += checks
        leg.nodes_added = vertices
        return leg, False

    def _finish(self, m: Mission, st: _Trees, result: MissionResult) -> None:
        """Tree sizes over the legs."""
        result.diagnostics = {"tree_vertices": sum(st.vertices), "ompl": OMPL_VERSION}


@dataclass
class OmplRRTConnect(_OmplTree):
    """OMPL's RRT-Connect (two trees), a fresh pair per leg; returns at the first solution."""

    description: ClassVar[str] = ("OMPL RRT-Connect, two trees per leg, first solution (<= 1 s "
                                  "per leg), our exact segment test.")

    name: str = "ompl-rrt-connect"
    profile: str = "default"
    time_per_leg_s: float = 1.0
    """Time limit per leg (it returns at the first solution)."""
    range: float = 0.0
    """Steering step in cells (0: OMPL's default, 0.2 x the space's extent)."""

    def _make(self, si) -> Any:
        return og.RRTConnect(si)


@dataclass
class OmplRRTstar(_OmplTree):
    """OMPL's RRT*, a fresh tree per leg, optimising for `time_per_leg_s`."""

    reproducible: ClassVar[bool] = False
    """Time-limited by design: how far it grows depends on the machine (docs/ompl.md)."""
    description: ClassVar[str] = ("OMPL RRT*, a tree per leg, optimises 0.05 s per leg, our "
                                  "exact segment test.")

    name: str = "ompl-rrt-star"
    profile: str = "default"
    time_per_leg_s: float = 0.05
    """Optimisation time per leg (RRT* uses all of it)."""
    range: float = 0.0
    """Steering step in cells (0: OMPL's default)."""
    goal_bias: float = 0.05

    def _make(self, si) -> Any:
        planner = og.RRTstar(si)
        planner.setGoalBias(float(self.goal_bias))
        return planner


@dataclass
class OmplBITstar(_OmplTree):
    """OMPL's BIT* (batch informed trees), a fresh search per leg, for `time_per_leg_s`."""

    reproducible: ClassVar[bool] = False
    """Time-limited by design: how far it grows depends on the machine (docs/ompl.md)."""
    description: ClassVar[str] = ("OMPL BIT*, a search per leg, optimises 0.05 s per leg, our "
                                  "exact segment test.")

    name: str = "ompl-bit-star"
    profile: str = "default"
    time_per_leg_s: float = 0.05
    """Optimisation time per leg (BIT* uses all of it)."""
    samples_per_batch: int = 100

    def _make(self, si) -> Any:
        planner = og.BITstar(si)
        planner.setSamplesPerBatch(int(self.samples_per_batch))
        return planner
