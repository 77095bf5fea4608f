"""IAPF: an improved artificial potential field planner, adapted to 2D occupancy grids.

Per leg a total field (attractive + goal-faded repulsive) is built on the grid once and
differentiated with `numpy.gradient`; a point then descends it with adaptive steps, escaping
local minima through tangent virtual targets. The stepping loop is a numba kernel that runs
in chunks of steps so that the deadline is checked from Python between chunks. The point only
moves along checked segments between rounded positions, so the raw path is collision-free by
construction before it goes through the common shortcut.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numba import njit

from mira.grid.occupancy import OccupancyGrid
from mira.planners.base import (
    REASON_DEADLINE,
    REASON_ITERATION_LIMIT,
    REASON_LOCAL_MINIMUM,
    LegResult,
    MissionResult,
    TimeBreakdown,
    failed_leg,
    past,
)
from mira.planners.geometry.collision import polyline_length, segment_free
from mira.planners.geometry.shortcut import shortcut_path
from mira.planners.legwise import LegwisePlanner, Mission

CHUNK_STEPS = 256
"""Steps the kernel runs between two deadline checks (a chunk costs well under a millisecond)."""

# Kernel return codes.
_RUNNING = 0
_SUCCESS = 1
_LOCAL_MINIMUM = 2
_ITERATION_LIMIT = 3

# Slots of the kernel's integer state vector.
_S_STEPS, _S_ESCAPES, _S_MODE, _S_ESC_LEFT, _S_NHIST, _S_NPATH, _S_CHECKS, _S_MINIMA = range(8)
_MODE_DESCEND = 0
_MODE_ESCAPE = 1


@dataclass(frozen=True)
class IAPFParams:
    """The IAPF profile (comparators.md section 13 defaults; lengths in cells)."""

    RANGES: ClassVar[dict] = {"alpha_min": (1e-6, 1e6), "alpha_max": (1e-6, 1e6),
        "window": (1, 2**31 - 1), "max_steps": (1, 2**31 - 1)}
    """Declared ranges (mira.planners.parameters; unlisted fields: their type's range)."""

    k_a: float = 1.0
    """Attractive gain."""
    k_r: float = 200.0
    """Repulsive gain."""
    rho0: float = 6.0
    """Repulsion range and the clearance at which the step reaches alpha_max."""
    d0: float = 20.0
    """Goal distance beyond which the attractive field turns conic."""
    alpha_min: float = 0.5
    """Smallest step."""
    alpha_max: float = 2.0
    """Largest step."""
    window: int = 10
    """W: steps over which the net displacement is measured by the local-minimum test."""
    r_esc: float = 8.0
    """Distance of the tangent virtual target."""
    k_esc: int = 15
    """Attractive-only steps towards a virtual target (at most)."""
    max_steps: int = 2000
    """Steps per leg before `iteration_limit`."""
    max_escapes: int = 20
    """Escapes per leg before `local_minimum`."""
    max_halvings: int = 3
    """Step halvings on a blocked segment before the point counts as stuck."""
    grad_eps: float = 1e-3
    """Gradient norm below which the point is at a local minimum."""
    stall_dist: float = 1.5
    """Net displacement over W steps below which the point is at a local minimum."""
    goal_tol: float = 1.5
    """Distance to the goal within which a free segment to it finishes the leg."""
    obstacle_potential: float = 1e5
    """The constant field value on obstacle cells (far above any free-cell value)."""

    def kernel_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """The kernel's float and int parameter vectors."""
        fp = np.array([self.alpha_min, self.alpha_max, self.rho0, self.r_esc, self.grad_eps,
                       self.stall_dist, self.goal_tol], dtype=np.float64)
        ip = np.array([self.window, self.k_esc, self.max_steps, self.max_escapes,
                       self.max_halvings], dtype=np.int64)
        return fp, ip


def potential_field(grid: OccupancyGrid, goal: tuple[int, int], p: IAPFParams) -> np.ndarray:
    """The total field U_att + U_rep of one leg on every cell (obstacles a large constant).

    The conic part is offset by -k_a d0^2 / 2 so the field is continuous at d0 (the spec's
    gradient, without a step that `numpy.gradient` would turn into a spurious ring).
    """
    rows, cols = np.indices(grid.shape, dtype=np.float64)
    d2 = (rows - goal[0]) ** 2 + (cols - goal[1]) ** 2
    d = np.sqrt(d2)
    u_att = np.where(d <= p.d0, 0.5 * p.k_a * d2, p.k_a * p.d0 * (d - 0.5 * p.d0))
    clear = grid.clearance
    inv = np.where(clear > 0, 1.0 / np.maximum(clear, 1e-12), 0.0)
    near = (clear > 0) & (clear < p.rho0)
    u_rep = np.where(near, 0.5 * p.k_r * (inv - 1.0 / p.rho0) ** 2 * d2 / (d2 + 1.0), 0.0)
    return np.where(grid.free, u_att + u_rep, p.obstacle_potential)


def field_gradient(field: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Row and column gradients of a cell field (central differences, contiguous float64)."""
    gr, gc = np.gradient(np.asarray(field, dtype=np.float64))
    return np.ascontiguousarray(gr), np.ascontiguousarray(gc)


@njit(cache=True, nogil=True)
def _bilinear(a: np.ndarray, r: float, c: float) -> float:
    """Bilinear interpolation of a cell array at a continuous position (clamped to the grid)."""
    h, w = a.shape
    r = min(max(r, 0.0), h - 1.0)
    c = min(max(c, 0.0), w - 1.0)
    r0 = int(math.floor(r))
    c0 = int(math.floor(c))
    r1 = min(r0 + 1, h - 1)
    c1 = min(c0 + 1, w - 1)
    fr = r - r0
    fc = c - c0
    top = a[r0, c0] * (1.0 - fc) + a[r0, c1] * fc
    bot = a[r1, c0] * (1.0 - fc) + a[r1, c1] * fc
    return top * (1.0 - fr) + bot * fr


@njit(cache=True, nogil=True)
def _rnd(x: float) -> int:
    """Nearest cell index (halves round up; positions are never far below zero)."""
    return int(math.floor(x + 0.5))


@njit(cache=True, nogil=True)
def _alpha(clear: np.ndarray, r: float, c: float, fp: np.ndarray) -> float:
    """Adaptive step alpha_max * clip(C(x) / rho0, alpha_min / alpha_max, 1)."""
    ratio = _bilinear(clear, r, c) / fp[2]
    return fp[1] * min(max(ratio, fp[0] / fp[1]), 1.0)


@njit(cache=True, nogil=True)
def _try_move(free, xf, ur, uc, a, ip, st) -> bool:
    """Move x by a along the unit (ur, uc) on a free segment, halving a up to ip[4] times."""
    r0 = _rnd(xf[0])
    c0 = _rnd(xf[1])
    for _ in range(ip[4] + 1):
        nr = xf[0] + a * ur
        nc = xf[1] + a * uc
        st[_S_CHECKS] += 1
        if segment_free(free, r0, c0, _rnd(nr), _rnd(nc)):
            xf[0] = nr
            xf[1] = nc
            return True
        a *= 0.5
    return False


@njit(cache=True, nogil=True)
def _record(xf, st, visits, path) -> None:
    """Count the visit to round(x), append it to the path unless it repeats, and count a step."""
    r = _rnd(xf[0])
    c = _rnd(xf[1])
    visits[r, c] += 1
    n = st[_S_NPATH]
    if path[n - 1, 0] != r or path[n - 1, 1] != c:
        path[n, 0] = r
        path[n, 1] = c
        st[_S_NPATH] = n + 1
    st[_S_STEPS] += 1


@njit(cache=True, nogil=True)
def _push_hist(xf, st, hist) -> None:
    """Push x into the W+1 ring of recent positions."""
    k = st[_S_NHIST] % hist.shape[0]
    hist[k, 0] = xf[0]
    hist[k, 1] = xf[1]
    st[_S_NHIST] += 1


@njit(cache=True, nogil=True)
def _stalled(xf, st, hist, ip, fp) -> bool:
    """True when the net displacement over the last W steps is below stall_dist."""
    if st[_S_NHIST] < ip[0] + 1:
        return False
    k = st[_S_NHIST] % hist.shape[0]  # the slot of the position W steps ago
    return math.hypot(xf[0] - hist[k, 0], xf[1] - hist[k, 1]) < fp[5]


@njit(cache=True, nogil=True)
def _visits3(visits, r, c) -> int:
    """Visits in the 3x3 block around (r, c)."""
    h, w = visits.shape
    total = 0
    for i in range(max(r - 1, 0), min(r + 2, h)):
        for j in range(max(c - 1, 0), min(c + 2, w)):
            total += visits[i, j]
    return total


@njit(cache=True, nogil=True)
def _tangent_target(free, xf, tr, tc, fp, st, out) -> bool:
    """Nearest-to-r_esc free cell along (tr, tc) reachable by a free segment; into out."""
    r0 = _rnd(xf[0])
    c0 = _rnd(xf[1])
    rad = fp[3]
    while rad >= 1.0:
        vr = _rnd(xf[0] + rad * tr)
        vc = _rnd(xf[1] + rad * tc)
        if vr != r0 or vc != c0:
            st[_S_CHECKS] += 1
            if segment_free(free, r0, c0, vr, vc):
                out[0] = vr
                out[1] = vc
                return True
        rad -= 1.0
    return False


@njit(cache=True, nogil=True)
def _choose_escape(free, cgr, cgc, visits, xf, goal, fp, st) -> bool:
    """Place the tangent virtual target in xf[2:4]; False when neither tangent has one.

    n_obs = -grad C points at the nearest obstacle (towards the goal when C is flat); of the
    two tangents +-perp(n_obs) the one whose target has fewer 3x3 visits wins, ties going to
    the smaller angle to t - x.
    """
    nr = -_bilinear(cgr, xf[0], xf[1])
    nc = -_bilinear(cgc, xf[0], xf[1])
    gr = goal[0] - xf[0]
    gc = goal[1] - xf[1]
    norm = math.hypot(nr, nc)
    if norm < 1e-9:
        nr, nc, norm = gr, gc, math.hypot(gr, gc)
        if norm < 1e-9:
            return False
    nr /= norm
    nc /= norm
    best_ok = False
    best_visits = 0
    best_cos = 0.0
    cand = np.empty(2, dtype=np.int64)
    for sign in (1.0, -1.0):
        tr = -nc * sign
        tc = nr * sign
        if not _tangent_target(free, xf, tr, tc, fp, st, cand):
            continue
        v = _visits3(visits, cand[0], cand[1])
        cos = tr * gr + tc * gc
        if not best_ok or v < best_visits or (v == best_visits and cos > best_cos):
            best_ok = True
            best_visits = v
            best_cos = cos
            xf[2] = cand[0]
            xf[3] = cand[1]
    return best_ok


@njit(cache=True, nogil=True)
def _at_goal(free, xf, goal, fp, st) -> bool:
    """Success test: |x - t| <= goal_tol and the segment round(x) -> t is free."""
    if math.hypot(xf[0] - goal[0], xf[1] - goal[1]) > fp[6]:
        return False
    st[_S_CHECKS] += 1
    return segment_free(free, _rnd(xf[0]), _rnd(xf[1]), goal[0], goal[1])


@njit(cache=True, nogil=True)
def _escape_step(free, clear, xf, fp, ip, st, visits, path) -> None:
    """One attractive-only step towards the virtual target; ends the escape when done."""
    dr = xf[2] - xf[0]
    dc = xf[3] - xf[1]
    dist = math.hypot(dr, dc)
    if dist < 1e-9 or st[_S_ESC_LEFT] <= 0:
        st[_S_MODE] = _MODE_DESCEND
        return
    a = min(_alpha(clear, xf[0], xf[1], fp), dist)
    moved = _try_move(free, xf, dr / dist, dc / dist, a, ip, st)
    _record(xf, st, visits, path)
    st[_S_ESC_LEFT] -= 1
    if not moved:
        st[_S_MODE] = _MODE_DESCEND


@njit(cache=True, nogil=True)
def _descend_step(free, gr, gc, clear, xf, fp, ip, st, hist, visits, path) -> bool:
    """One normalised gradient step; True when the local-minimum test fires."""
    g_r = _bilinear(gr, xf[0], xf[1])
    g_c = _bilinear(gc, xf[0], xf[1])
    norm = math.hypot(g_r, g_c)
    if norm < fp[4]:
        return True
    a = _alpha(clear, xf[0], xf[1], fp)
    moved = _try_move(free, xf, -g_r / norm, -g_c / norm, a, ip, st)
    _record(xf, st, visits, path)
    if not moved:
        return True
    _push_hist(xf, st, hist)
    return _stalled(xf, st, hist, ip, fp)


@njit(cache=True, nogil=True)
def _advance(free, gr, gc, clear, cgr, cgc, goal, fp, ip, xf, st, hist, visits, path,
             chunk) -> int:
    """Run up to `chunk` steps of the leg from the state (xf, st, ...); returns a code.

    xf = (x_r, x_c, v_r, v_c): position and virtual target; st = the integer state slots.
    Every loop pass either takes a step or starts/ends an escape, so the loop is bounded by
    max_steps and max_escapes.
    """
    done = 0
    while True:
        if _at_goal(free, xf, goal, fp, st):
            return _SUCCESS
        if st[_S_STEPS] >= ip[2]:
            return _ITERATION_LIMIT
        if done >= chunk:
            return _RUNNING
        if st[_S_MODE] == _MODE_ESCAPE:
            before = st[_S_STEPS]
            _escape_step(free, clear, xf, fp, ip, st, visits, path)
            done += st[_S_STEPS] - before
            if st[_S_MODE] == _MODE_DESCEND:
                st[_S_NHIST] = 0
                _push_hist(xf, st, hist)
            continue
        before = st[_S_STEPS]
        minimum = _descend_step(free, gr, gc, clear, xf, fp, ip, st, hist, visits, path)
        done += st[_S_STEPS] - before
        if not minimum:
            continue
        st[_S_MINIMA] += 1
        if st[_S_ESCAPES] >= ip[3]:
            return _LOCAL_MINIMUM
        if not _choose_escape(free, cgr, cgc, visits, xf, goal, fp, st):
            return _LOCAL_MINIMUM
        st[_S_ESCAPES] += 1
        st[_S_MODE] = _MODE_ESCAPE
        st[_S_ESC_LEFT] = ip[1]


@dataclass
class _LegState:
    """The kernel's mutable state for one leg (resumable between chunks)."""

    xf: np.ndarray
    st: np.ndarray
    hist: np.ndarray
    visits: np.ndarray
    path: np.ndarray

    @classmethod
    def start(cls, shape: tuple[int, int], s: np.ndarray, p: IAPFParams) -> _LegState:
        """State at the leg's start s: descending, empty window, path [s]."""
        xf = np.array([s[0], s[1], s[0], s[1]], dtype=np.float64)
        st = np.zeros(8, dtype=np.int64)
        hist = np.zeros((p.window + 1, 2), dtype=np.float64)
        path = np.empty((p.max_steps + 2, 2), dtype=np.int64)
        path[0] = s
        st[_S_NPATH] = 1
        hist[0] = xf[:2]
        st[_S_NHIST] = 1
        return cls(xf, st, hist, np.zeros(shape, dtype=np.int32), path)

    def raw_path(self, goal: np.ndarray | None) -> np.ndarray:
        """The rounded positions so far (deduplicated), plus the goal when given."""
        path = self.path[: self.st[_S_NPATH]].copy()
        if goal is not None and not np.array_equal(path[-1], goal):
            path = np.vstack([path, goal.reshape(1, 2)])
        return path


_REASONS = {_LOCAL_MINIMUM: REASON_LOCAL_MINIMUM, _ITERATION_LIMIT: REASON_ITERATION_LIMIT}


@dataclass
class _FieldMission:
    """IAPF's mission state: the clearance gradient (one per map) and every leg's raw path."""

    clear_grad: tuple[np.ndarray, np.ndarray]
    raw_paths: list[np.ndarray]


class IAPFPlanner(LegwisePlanner):
    """Improved artificial potential field planner: a 2D grid adaptation (comparators.md s.11).

    Source status: MIRA's ref12 could not be identified with certainty; this adapts the
    closest public match, the improved APF of *Robot* (2024, doi:10.13973/j.cnki.robot.240209):
    a repulsive field faded near the goal (goal unreachability), temporary targets along
    obstacle-boundary tangents (local-minimum escape) and steps adapted to obstacle crowding.
    Here the field lives on the occupancy grid (bilinear lookups at continuous positions) and
    the point only moves along collision-checked segments. Deterministic: the rng is ignored.
    Nothing persists between legs; it fails often, cleanly, with `local_minimum` or
    `iteration_limit`.
    """

    name = "iapf"
    profile = "default"
    honours_ceiling = False
    accepts_updates = False

    def __init__(self, params: IAPFParams | None = None) -> None:
        """A planner with the given profile (default: the spec's defaults)."""
        self.params = params or IAPFParams()

    def _start(self, m: Mission) -> _FieldMission:
        """The clearance gradient, shared by every leg's adaptive steps and escapes."""
        return _FieldMission(field_gradient(m.grid.clearance), [])

    def _leg(self, m: Mission, state: _FieldMission, j: int) -> tuple[LegResult, bool]:
        """Leg j by field descent with escapes, then shortcut; later legs go on after it."""
        s, t = m.ends(j)
        leg, raw = self._plan_leg(m.grid, s, t, state.clear_grad, m.deadline, m.times)
        state.raw_paths.append(raw)
        m.counters.collision_checks += leg.collision_checks
        m.counters.search_expansions += leg.search_expansions
        return leg, leg.failure_reason == REASON_DEADLINE

    def _finish(self, m: Mission, state: _FieldMission, result: MissionResult) -> None:
        """Escapes over the legs; the raw (pre-shortcut) paths for figures."""
        result.diagnostics = {"escapes": sum(int(leg.diagnostics.get("escapes", 0))
                                             for leg in result.legs)}
        result.artifacts = {"raw_paths": state.raw_paths}

    def _plan_leg(self, grid: OccupancyGrid, s: np.ndarray, t: np.ndarray,
                  clear_grad: tuple[np.ndarray, np.ndarray], deadline: float,
                  times: TimeBreakdown) -> tuple[LegResult, np.ndarray]:
        """One leg: build the field, step in chunks (deadline between them), shortcut."""
        t0 = time.perf_counter()
        if np.array_equal(s, t):
            path = s.reshape(1, 2).copy()
            return LegResult(True, path, 0.0, raw_length=0.0,
                             diagnostics={"steps": 0, "escapes": 0}), path
        p = self.params
        gr, gc = field_gradient(potential_field(grid, (int(t[0]), int(t[1])), p))
        fp, ip = p.kernel_arrays()
        state = _LegState.start(grid.shape, s, p)
        code = _RUNNING
        while code == _RUNNING:
            if past(deadline):
                break
            code = _advance(grid.free, gr, gc, grid.clearance, clear_grad[0], clear_grad[1],
                            t, fp, ip, state.xf, state.st, state.hist, state.visits,
                            state.path, CHUNK_STEPS)
        t1 = time.perf_counter()
        times.queries += t1 - t0
        st = state.st
        diag = {"steps": int(st[_S_STEPS]), "escapes": int(st[_S_ESCAPES]),
                "local_minima": int(st[_S_MINIMA])}
        if code != _SUCCESS:
            reason = REASON_DEADLINE if code == _RUNNING else _REASONS[code]
            leg = failed_leg(reason, t1 - t0, **diag)
            leg.collision_checks = int(st[_S_CHECKS])
            leg.search_expansions = int(st[_S_STEPS])
            return leg, state.raw_path(None)
        raw = state.raw_path(t)
        waypoints, checks = shortcut_path(grid, raw)
        t2 = time.perf_counter()
        times.post += t2 - t1
        leg = LegResult(True, waypoints, polyline_length(waypoints),
                        raw_length=polyline_length(raw),
                        collision_checks=int(st[_S_CHECKS]) + checks,
                        search_expansions=int(st[_S_STEPS]), time_s=t2 - t0, diagnostics=diag)
        return leg, raw

