"""Compile (or load from numba's cache) every jitted kernel before anything is timed.

numba compiles a function on its first call for each argument type, so the first run of a
planner in a process would otherwise include that cost in its wall time. Workers and
`mira plan` call `warm_up()` once before timing anything.
"""

from __future__ import annotations

import functools
import os
import time
from collections.abc import Callable, Iterable

import numpy as np

from mira.grid.occupancy import OccupancyGrid
from mira.planners.base import Budget, MapUpdate
from mira.planners.geometry.collision import (
    greedy_shortcut,
    pairs_free,
    segments_free,
    supercover_cells,
)
from mira.planners.graph import kernels as K


def _kernels() -> None:
    free = np.ones((4, 4), dtype=np.bool_)
    free.setflags(write=False)  # grids are read-only; numba types them apart from writable ones
    seg = np.array([[0, 0, 3, 3]], dtype=np.int64)
    segments_free(free, seg)
    pairs_free(free, seg[:, :2].copy(), np.array([[0, 0]], dtype=np.int64))
    supercover_cells(0, 0, 3, 2)
    greedy_shortcut(free, np.array([[0, 0], [1, 1], [2, 2]], dtype=np.int64))
    coords = np.array([[0.0, 0.0], [1.0, 1.0]])
    K.nearest(coords, coords)
    K.nearest_distance(coords, coords)
    K.nearest_index(coords, coords)
    K.polyline_distance(coords, coords)
    K.component_labels(2, np.array([[0, 1]], dtype=np.int64))
    cum = K.cumulative_arc(coords)
    K.points_at_arc(coords, cum, np.array([0.5]))
    K.project_arc(coords, cum, coords)
    clearance = np.ones((4, 4))
    clearance.setflags(write=False)
    K.snap_cells(free, clearance, coords)
    K.snap_cells(free, np.ones((4, 4), dtype=np.int64), coords)  # MIRA-PRM snaps on its EDT
    ids = np.array([0, 1], dtype=np.int64)
    K.incremental_knn_pairs(coords, ids, coords, ids + 2, ids + 1)


def _map_preparation() -> None:
    """MIRA-PRM's per-map kernels on a map with several pyramid levels."""
    from mira.planners.mira_prm.mapprep import build_mira_map, build_regions
    from mira.planners.mira_prm.regions import pulled_route

    free = np.ones((40, 40), dtype=bool)
    free[10:30, 20] = False
    grid = OccupancyGrid(free, name="warm-up")
    build_mira_map(grid)
    pulled_route(build_regions(grid), (15, 5), (15, 35))


def _refine_stages() -> None:
    """Every EvidenceAlignedRefine stage with the argument types MIRA-PRM passes it."""
    from dataclasses import replace

    from mira.planners.graph.roadmap import Roadmap
    from mira.planners.mira_prm.diagnose import diagnose
    from mira.planners.mira_prm.fields import edt_sq, mark_near, mark_near_free
    from mira.planners.mira_prm.placement import guide_chain
    from mira.planners.mira_prm.refine import evidence_aligned_refine

    free = np.ones((12, 12), dtype=bool)
    free[:, 6] = False
    grid = OccupancyGrid(free, name="warm-up")
    rm = Roadmap(grid, capacity=8)
    rm.add_nodes(np.array([[2, 2], [9, 9], [2, 9]], dtype=np.int64))
    samples = np.array([[2.0, 4.0], [2.0, 6.0], [5.0, 8.0]])
    guide = np.array([[2.0, 2.0], [2.0, 9.0], [9.0, 9.0]])
    nodes = rm.cells.astype(np.float64)
    comp = np.array([0, 1, 1], dtype=np.int64)
    base = diagnose(samples, nodes, 1.0, success=True, raw_path=nodes, raw_length=20.0,
                    guide_length=14.0, expansions=3, n_nodes=3)
    for d in (replace(base, success=False), base):
        for g in (guide, guide[:0]):
            evidence_aligned_refine(grid, d, samples, g, nodes, comp, 0, 1, 1.0, 8,
                                    np.random.default_rng(0), clearance=edt_sq(grid.free),
                                    node_at=rm.node_at)
    poly = guide.astype(np.int64)
    poly.setflags(write=False)  # guides are read-only
    chain = guide_chain(grid.free, poly, 8)  # the anytime profile's rounds
    guide_chain(grid.free, poly, 8, 2)
    mark_near(np.zeros(grid.shape, dtype=bool), chain, 2.0)
    mark_near_free(np.zeros(grid.shape, dtype=bool), grid.free, np.zeros(grid.shape, dtype=bool),
                   chain, 2.0)


def _planner_specs() -> list[tuple[str, str]]:
    """Every registered (algorithm, profile), in registry order."""
    from mira.planners.registry import REGISTRY

    return [(name, profile) for name, spec in REGISTRY.items() for profile in spec.profiles]


def _planner(name: str, profile: str) -> None:
    """One tiny mission of one planner profile, through a wall with a gap (so roadmap
    planners also refine and repair)."""
    from mira.planners.registry import REGISTRY

    free = np.ones((16, 20), dtype=bool)
    free[:, 10] = False
    free[6:10, 10] = True
    grid = OccupancyGrid(free, name="warm-up")
    poses = np.array([[2, 2], [13, 17], [2, 17]], dtype=np.int64)
    closure = MapUpdate(1, np.array([[9, 10]], dtype=np.int64), "warm-up")
    planner = REGISTRY[name].factory(profile)
    rng = np.random.default_rng(0)
    deadline = time.perf_counter() + 5.0
    if planner.accepts_updates:
        planner.plan_mission(OccupancyGrid(free), poses, rng, Budget(12), deadline,
                             updates=[closure])
    else:
        planner.plan_mission(grid, poses, rng, Budget(12), deadline)


def _steps(planners: Iterable[tuple[str, str]] | None = None
           ) -> list[tuple[str, Callable[[], None]]]:
    """The warm-up in named, independent steps: the kernels, then one tiny mission per
    (algorithm, profile), of every registered one or only of `planners`."""
    wanted = None if planners is None else set(planners)
    specs = [s for s in _planner_specs() if wanted is None or s in wanted]
    return [("kernels", _kernels), ("map-preparation", _map_preparation),
            ("refine-stages", _refine_stages)] + [
        (f"planner-{name}-{profile}", functools.partial(_planner, name, profile))
        for name, profile in specs]


CLAIMS_ENV = "MIRA_WARMUP_CLAIMS"
"""A folder shared by the workers of one `mira run`: each warm-up step is claimed there by the
first worker to create its file, so the workers compile disjoint shares at once instead of
each compiling everything (numba's cache then hands every worker the others' kernels)."""

_warmed: set[str] = set()


CLAIM_WAIT_S = 300.0
"""How long a worker waits for a step another worker claimed before compiling it itself."""


def warm_up(planners: Iterable[tuple[str, str]] | None = None) -> None:
    """Call every compiled kernel and the planners' code once (every registered planner, or
    the (algorithm, profile) pairs of `planners`), so later timings exclude JIT; once each
    per process. With a claims folder (`CLAIMS_ENV`) a worker first runs the steps no other
    worker has claimed, then the others once their claimer is done (loaded from numba's
    cache, not compiled twice)."""
    steps = [(key, step) for key, step in _steps(planners) if key not in _warmed]
    claims = os.environ.get(CLAIMS_ENV)
    if claims and os.path.isdir(claims):
        for key, step in steps:
            try:
                os.close(os.open(os.path.join(claims, key), os.O_CREAT | os.O_EXCL))
            except OSError:
                continue  # another worker compiles it
            step()
            _warmed.add(key)
            open(os.path.join(claims, key + ".done"), "w").close()
        for key, _ in steps:
            if key not in _warmed:
                _wait_for(os.path.join(claims, key + ".done"))
    for key, step in steps:
        if key not in _warmed:
            step()
            _warmed.add(key)


def _wait_for(path: str) -> None:
    """Until `path` exists (its step compiled into the cache), at most CLAIM_WAIT_S."""
    until = time.monotonic() + CLAIM_WAIT_S
    while not os.path.exists(path) and time.monotonic() < until:
        time.sleep(0.05)
