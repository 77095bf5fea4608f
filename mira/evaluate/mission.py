"""Run one planner on one mission, time it end to end, then validate and score it (untimed)."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass
from typing import Any

import numpy as np

from mira.evaluate.outcome import settle
from mira.evaluate.reference import ReferenceLeg, reference_legs
from mira.grid.occupancy import OccupancyGrid
from mira.planners.base import Budget, MapUpdate, MissionResult
from mira.planners.prepared import PrepTiming, prep_timing
from mira.planners.registry import get_spec
from mira.util import protocol
from mira.util.protocol import DEADLINE_S, PAR_FACTOR, par2
from mira.validate.validator import ValidationReport, validate_mission


@dataclass
class Evaluation:
    """A planner's result on a mission with its independent validation and A* reference."""

    algorithm: str
    profile: str
    seed: int
    node_ceiling: int | None
    deadline_s: float
    poses: np.ndarray
    result: MissionResult
    wall_time_s: float
    validation: ValidationReport
    reference: list[ReferenceLeg]
    par_factor: float = PAR_FACTOR
    prep_cold_s: float = 0.0
    """Per-map preparation this planner needs, built from nothing (`prepared.PrepTiming`)."""
    prep_warm_s: float = 0.0
    """What this run spent obtaining it before its timer started (a lookup when cached)."""

    @property
    def within_ceiling(self) -> bool:
        """True when the resident-node maximum respects the ceiling (util.protocol)."""
        return protocol.within_ceiling(self.result.counters.nodes_resident_max,
                                       self.node_ceiling)

    @property
    def validated(self) -> bool:
        """Succeeded before the deadline, within the ceiling, and the validator found nothing
        (util.protocol.is_validated)."""
        return protocol.is_validated(self.result.success, self.validation.valid,
                                     self.wall_time_s, self.deadline_s, self.within_ceiling)

    @property
    def par2_s(self) -> float:
        """PAR-2 score with the protocol's factor (util.protocol.par2)."""
        return par2(self.wall_time_s, self.validated, self.deadline_s, self.par_factor)

    @property
    def path_length(self) -> float:
        """Total delivered length over the legs that returned a path."""
        return float(sum(leg.length for leg in self.result.legs if leg.success))

    @property
    def reference_length(self) -> float:
        """Sum of the reference (shortcut A*) leg lengths."""
        return float(sum(ref.length for ref in self.reference))

    @property
    def ref_ratio(self) -> float:
        """path_length / reference_length for a successful mission, NaN otherwise."""
        ref = self.reference_length
        if not self.result.success or not math.isfinite(ref) or ref <= 0:
            return math.nan
        return self.path_length / ref

    def legs_waypoints(self) -> list[list[list[int]]]:
        """Delivered legs as JSON-ready lists of [row, col] (failed legs are empty)."""
        return [leg.waypoints.astype(int).tolist() for leg in self.result.legs]

    def to_json(self) -> dict:
        """The `mira plan --json` document."""
        legs = []
        for j, leg in enumerate(self.result.legs):
            ref = self.reference[j] if j < len(self.reference) else None
            legs.append(
                {
                    "leg": j + 1,
                    "success": leg.success,
                    "failure_reason": leg.failure_reason,
                    "length": _num(leg.length) if leg.success else None,
                    "reference_length": _num(ref.length) if ref else None,
                    "reference_grid_length": _num(ref.grid_length) if ref else None,
                    "collision_checks": leg.collision_checks,
                    "search_expansions": leg.search_expansions,
                    "time_s": leg.time_s,
                }
            )
        return {
            "algorithm": self.algorithm,
            "profile": self.profile,
            "seed": self.seed,
            "node_ceiling": self.node_ceiling,
            "status": self.result.status,
            "failure_reason": self.result.failure_reason,
            "success": self.result.success,
            "validated": self.validated,
            "poses": self.poses.astype(int).tolist(),
            "legs": self.legs_waypoints(),
            "legs_completed": self.result.legs_completed,
            "path_length": self.path_length,
            "reference_length": _num(self.reference_length),
            "ref_ratio": _num(self.ref_ratio),
            "wall_time_s": self.wall_time_s,
            "prep_cold_s": self.prep_cold_s,
            "prep_warm_s": self.prep_warm_s,
            "par2_s": self.par2_s,
            "times": vars(self.result.times).copy(),
            **self.result.counters_dict(),
            **{k: v for k, v in self.validation.to_dict().items() if k != "path_length"},
            "validated_path_length": self.validation.path_length,
            "leg_results": legs,
            "events": self.result.events,
        }


def _num(x: float) -> float | None:
    """JSON has no inf/NaN: map them to null."""
    return float(x) if math.isfinite(x) else None


def fresh_grid(grid: OccupancyGrid) -> OccupancyGrid:
    """A cache-free copy of `grid` (same cells, resolution, name and meta): a run planning on
    it pays for its own clearance and component maps, whatever ran before it in this process,
    and pickling it ships no cached arrays. Only the map's identity (its digest) and free-cell
    count are carried over; per-map structures come from `planners.prepared`, keyed by it."""
    copy = OccupancyGrid(grid.free, grid.resolution, grid.name, dict(grid.meta))
    copy.__dict__["_digest"] = grid.digest()
    copy.__dict__["free_count"] = grid.free_count
    return copy


@dataclass(frozen=True)
class PlanningCall:
    """A planner set up for one map: the call `evaluate_mission` times (and a memory pass
    may repeat untimed). Built by `planning_call`."""

    planner: Any
    grid: OccupancyGrid
    """The cache-free copy of the map it plans on (`fresh_grid`)."""
    budget: Budget
    node_ceiling: int | None
    """The ceiling it honours: None for ceiling-exempt planners (they record no ceiling)."""
    updates: Sequence[MapUpdate] = ()

    def prepare(self) -> PrepTiming:
        """Build (or fetch from the cache) the planner's per-map preparation; untimed."""
        return prep_timing(self.planner, self.grid)

    def __call__(self, poses: np.ndarray, rng: np.random.Generator,
                 deadline: float) -> MissionResult:
        """Plan the mission `poses` until the absolute `deadline` (time.perf_counter)."""
        return self.planner.plan_mission(self.grid, poses, rng, self.budget, deadline,
                                         updates=self.updates)


def planning_call(grid: OccupancyGrid, algorithm: str, *, profile: str | None = None,
                  overrides: dict | None = None, node_ceiling: int | None = None,
                  updates: Sequence[MapUpdate] = ()) -> PlanningCall:
    """A fresh planner for `algorithm` (profile, overrides) with its budget, on a cache-free
    copy of `grid`; the ceiling is dropped for ceiling-exempt planners."""
    spec = get_spec(algorithm)
    planner = spec.factory(profile, overrides)
    prepare = getattr(planner, "prepare", None)
    if callable(prepare):  # e.g. an external program's start-up, like warm_up(): untimed
        prepare()
    node_ceiling = spec.bound_ceiling(node_ceiling)
    # A roadmap cannot hold more nodes than the map has free cells: a campaign's ceiling above
    # that binds at the free-cell count (the record keeps the ceiling the design names, so a
    # small map stays in its ceiling's group; `mira plan --ceiling` refuses such a ceiling).
    binding = None if node_ceiling is None else min(node_ceiling, grid.free_count)
    return PlanningCall(planner, fresh_grid(grid), Budget(node_ceiling=binding),
                        node_ceiling, updates)


def evaluate_mission(
    grid: OccupancyGrid,
    poses: np.ndarray,
    algorithm: str,
    rng: np.random.Generator,
    *,
    seed: int = 0,
    node_ceiling: int | None = None,
    deadline_s: float = DEADLINE_S,
    profile: str | None = None,
    updates: Sequence[MapUpdate] = (),
    overrides: dict | None = None,
    par_factor: float = PAR_FACTOR,
    probe: AbstractContextManager | None = None,
) -> Evaluation:
    """Plan `poses` with `algorithm` under the deadline, then validate and reference (untimed).

    With `updates` (closures between legs, for planners that accept them) each leg is
    validated and referenced on the map as it was when that leg was planned. A `probe`
    (e.g. the runner's RSS probe) is entered just before the clock starts and left just after
    it stops, so whatever it measures stays outside the timed call. A run that overran the
    deadline is a `timeout`, whatever the planner claimed (`mira.evaluate.outcome`).
    """
    call = planning_call(grid, algorithm, profile=profile, overrides=overrides,
                         node_ceiling=node_ceiling, updates=updates)
    poses = np.asarray(poses, dtype=np.int64).reshape(-1, 2)
    prep = call.prepare()
    with probe if probe is not None else nullcontext():
        t0 = time.perf_counter()
        result = call(poses, rng, t0 + deadline_s)
        wall = time.perf_counter() - t0
    result = settle(result, wall, deadline_s)  # an overrun is a timeout (evaluate.outcome)
    legs = [leg.waypoints for leg in result.legs]
    validation, reference = _check_by_map_version(grid, poses, legs, updates)
    return Evaluation(
        algorithm=algorithm,
        profile=call.planner.profile,
        seed=seed,
        node_ceiling=call.node_ceiling,
        deadline_s=deadline_s,
        poses=poses,
        result=result,
        wall_time_s=wall,
        validation=validation,
        reference=reference,
        par_factor=par_factor,
        prep_cold_s=prep.cold_s,
        prep_warm_s=prep.warm_s,
    )


def map_versions(grid: OccupancyGrid, n_legs: int,
                 updates: Sequence[MapUpdate]) -> list[tuple[int, int, OccupancyGrid]]:
    """(first leg, end leg, grid) spans: the map each leg was planned on."""
    cuts = sorted({min(max(u.before_leg, 0), n_legs) for u in updates} - {0})
    spans, start, current = [], 0, grid
    for cut in [*cuts, n_legs]:
        if cut > start:
            spans.append((start, cut, current))
        for u in updates:
            if u.before_leg == cut:
                current = current.with_blocked(u.cells)
        start = cut
    return spans


def validate_by_map_version(grid: OccupancyGrid, poses: np.ndarray,
                            legs: Sequence[np.ndarray], updates: Sequence[MapUpdate] = ()
                            ) -> ValidationReport:
    """Validate delivered legs, each on the map as it was when that leg was planned (the
    closed map from a closure on); without updates, on `grid` itself."""
    if not updates:
        return validate_mission(grid, poses, legs)
    spans = map_versions(grid, len(poses) - 1, updates)
    return merge_reports([validate_mission(g, poses[a:b + 1], legs[a:b]) for a, b, g in spans])


def _check_by_map_version(grid: OccupancyGrid, poses: np.ndarray, legs: list[np.ndarray],
                          updates: Sequence[MapUpdate]
                          ) -> tuple[ValidationReport, list[ReferenceLeg]]:
    validation = validate_by_map_version(grid, poses, legs, updates)
    if not updates:
        return validation, reference_legs(grid, poses)
    reference = []
    for a, b, g in map_versions(grid, len(poses) - 1, updates):
        reference.extend(reference_legs(g, poses[a:b + 1]))
    return validation, reference


def merge_reports(reports: list[ValidationReport]) -> ValidationReport:
    """Combine the validation of consecutive leg groups into one mission report."""
    clear = [r.min_clearance for r in reports if r.min_clearance is not None]
    return ValidationReport(
        valid=all(r.valid for r in reports),
        collision_cells=sum(r.collision_cells for r in reports),
        out_of_bounds_cells=sum(r.out_of_bounds_cells for r in reports),
        invalid_segments=sum(r.invalid_segments for r in reports),
        goal_mismatches=sum(r.goal_mismatches for r in reports),
        min_clearance=min(clear) if clear else None,
        path_length=sum(r.path_length for r in reports),
        n_legs=sum(r.n_legs for r in reports),
        n_segments=sum(r.n_segments for r in reports),
    )
