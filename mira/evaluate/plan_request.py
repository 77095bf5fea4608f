"""One mission as `mira plan` asks for it: the planner (a name, a plug-in class or a program),
the poses in cells or in the map frame, closures from the map's sidecar, the seed's random
generator, the per-map preparation, then the timed, validated evaluation and its JSON document.

The command line only parses options into a `PlanRequest` and prints what `plan_request`
returns; every rule of a single plan (which planner, which poses are allowed, how closures are
read, which random stream a seed gives) lives here.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mira.campaign.spec import LIMITS
from mira.errors import InputError
from mira.evaluate.mission import Evaluation, evaluate_mission, planning_call
from mira.grid.frame import (
    MapFrame,
    parse_world_poses,
    world_points,
    world_poses_to_cells,
)
from mira.grid.map_files import closures_path, load_closures, load_grid
from mira.grid.missions import check_poses, format_poses, parse_poses
from mira.grid.occupancy import OccupancyGrid
from mira.planners.base import MapUpdate
from mira.planners.registry import get_spec, resolve_planner, supports_updates
from mira.util.protocol import DEADLINE_S
from mira.util.seeding import run_rng, stable_key

FRAMES = ("cells", "world")
"""Pose frames: cells (row, col) or world (x, y in metres in a ROS map's frame)."""
SLOW_PREPARE_S = 1.0
"""A map whose preparation takes longer than this is announced (large maps)."""


@dataclass(frozen=True)
class PlanRequest:
    """What `mira plan` was asked: the map, the poses text, the planner and its budget."""

    map_path: Path
    poses: str
    algorithm: str | None = "astar"
    command: str | None = None
    profile: str | None = None
    seed: int = 0
    ceiling: int | None = None
    deadline_s: float = DEADLINE_S
    close: Sequence[str] = ()
    frame: str = "cells"
    base_dir: Path = field(default_factory=Path.cwd)
    """Where a plug-in class is imported from and a program is run."""


@dataclass(frozen=True)
class PlannedMission:
    """The outcome of a request: the map, its frame (world) or None, the poses in cells, the
    algorithm name it ran under, the evaluation and its JSON document."""

    grid: OccupancyGrid
    frame: MapFrame | None
    poses: np.ndarray
    algorithm: str
    evaluation: Evaluation
    doc: dict


def check_frame(frame: str) -> None:
    """InputError unless `frame` names a known frame."""
    if frame not in FRAMES:
        raise InputError(f"--frame {frame!r}: expected one of {', '.join(FRAMES)}")


def map_frame(grid: OccupancyGrid, frame: str) -> MapFrame | None:
    """The map's MapFrame for the world frame (InputError when it has none), else None."""
    check_frame(frame)
    return MapFrame.of_grid(grid) if frame == "world" else None


def cell_poses(text: str, mframe: MapFrame | None) -> np.ndarray:
    """Poses text as (n, 2) cells: parsed as cells, or as world points converted to cells."""
    if mframe is None:
        return parse_poses(text)
    return world_poses_to_cells(mframe, parse_world_poses(text))


def checked_poses(grid: OccupancyGrid, poses: np.ndarray, mframe: MapFrame | None) -> None:
    """The poses are within the size budget and free on the map (`check_poses`), naming the
    world points beside their cells in the world frame."""
    if len(poses) > LIMITS.targets + 1:
        raise InputError(f"--poses: {len(poses):,d} poses is more than the limit of "
                         f"{LIMITS.targets + 1:,d}")
    try:
        check_poses(grid, poses)
    except InputError as exc:
        if mframe is None:
            raise
        where = "; ".join(f"{x:g},{y:g} m -> cell {r},{c}" for (x, y), (r, c) in zip(
            world_points(mframe.cells_to_world(poses)), poses.tolist(), strict=True))
        raise InputError(f"{exc} (cell centres of the world poses: {where})") from None


def closure_updates(map_path: Path, grid: OccupancyGrid, items: Sequence[str], n_legs: int,
                    algorithm: str) -> list[MapUpdate]:
    """`EVENT:LEG` items (LEG from 1) as map updates from the map's closures sidecar."""
    if not items:
        return []
    if not supports_updates(algorithm):
        raise InputError(f"--close: algorithm '{algorithm}' does not take map updates")
    closures = load_closures(map_path, shape=grid.shape)
    updates = []
    for item in items:
        name, sep, leg = item.rpartition(":")
        if not sep or not leg.strip().isdigit():
            raise InputError(f"--close '{item}': expected EVENT:LEG, e.g. gate-lower:5")
        if name not in closures:
            raise InputError(f"--close '{item}': no event '{name}' in "
                             f"{closures_path(map_path)} (events: "
                             f"{', '.join(closures) or 'none'})")
        k = int(leg)
        if not 1 <= k <= n_legs:
            raise InputError(f"--close '{item}': LEG must be between 1 and {n_legs}")
        updates.append(MapUpdate(k - 1, closures[name], name))
    return updates


def plan_rng(grid: OccupancyGrid, poses: np.ndarray, algorithm: str,
             seed: int) -> np.random.Generator:
    """The seed's random stream for one plan: the campaign recipe (`run_rng`) on the key of
    this map, these poses and this algorithm."""
    return run_rng(stable_key("plan", grid.digest(), format_poses(poses), algorithm), seed)


def prepare(grid: OccupancyGrid, algorithm: str, profile: str | None, ceiling: int | None,
            notice: Callable[[str], None] | None = None) -> float:
    """Build the planner's per-map preparation (cached for the run that follows); `notice`
    hears a line when it takes more than SLOW_PREPARE_S and another when done. Returns its
    seconds."""
    call = planning_call(grid, algorithm, profile=profile, node_ceiling=ceiling)
    t0 = time.perf_counter()
    timer = None
    if notice is not None:
        timer = threading.Timer(SLOW_PREPARE_S, lambda: notice(
            f"preparing {grid.height:,d} x {grid.width:,d} map for {algorithm} "
            "(clearance, components, guide pyramid; done once per map) ..."))
        timer.daemon = True
        timer.start()
    try:
        call.prepare()
    finally:
        if timer is not None:
            timer.cancel()
    took = time.perf_counter() - t0
    if notice is not None and took > SLOW_PREPARE_S:
        notice(f"map prepared in {took:.1f} s")
    return took


def with_world(doc: dict, mframe: MapFrame) -> dict:
    """The plan document with the map frame beside the cells: poses and legs in metres (cell
    centres) and every length also in metres."""
    m = mframe.metres
    doc = dict(doc)
    doc["frame"] = "world"
    doc["map_frame"] = mframe.to_dict()
    doc["poses_m"] = world_points(mframe.cells_to_world(doc["poses"]))
    doc["legs_m"] = [world_points(mframe.cells_to_world(leg)) for leg in doc["legs"]]
    for key in ("path_length", "reference_length", "validated_path_length", "min_clearance"):
        doc[f"{key}_m"] = m(doc.get(key))
    doc["leg_results"] = [{**leg, "length_m": m(leg["length"]),
                           "reference_length_m": m(leg["reference_length"])}
                          for leg in doc["leg_results"]]
    return doc


def plan_request(req: PlanRequest,
                 notice: Callable[[str], None] | None = None) -> PlannedMission:
    """Plan, validate and document one mission as asked; InputError for bad input."""
    from mira.warmup import warm_up

    check_frame(req.frame)
    target = None if req.command is not None and req.algorithm == "astar" else req.algorithm
    algorithm = resolve_planner(target, req.command, req.base_dir)
    get_spec(algorithm).factory(req.profile)
    grid = load_grid(req.map_path)
    mframe = map_frame(grid, req.frame)
    poses = cell_poses(req.poses, mframe)
    if req.ceiling is not None and req.ceiling > grid.free_count:
        raise InputError(f"--ceiling {req.ceiling:,d}: more than the map's "
                         f"{grid.free_count:,d} free cells ({req.map_path})")
    checked_poses(grid, poses, mframe)
    updates = closure_updates(req.map_path, grid, req.close, len(poses) - 1, algorithm)
    rng = plan_rng(grid, poses, algorithm, req.seed)
    warm_up()
    prepare(grid, algorithm, req.profile, req.ceiling, notice)
    ev = evaluate_mission(grid, poses, algorithm, rng, seed=req.seed,
                          node_ceiling=req.ceiling, deadline_s=req.deadline_s,
                          profile=req.profile, updates=updates)
    doc: dict[str, Any] = ev.to_json() if mframe is None else with_world(ev.to_json(), mframe)
    return PlannedMission(grid, mframe, poses, algorithm, ev, doc)
