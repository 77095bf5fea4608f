"""Tasks: guided chunks of runs, each carrying only the maps and missions it needs.

`run_task` is the worker entry point joblib / Dask ship to processes: it stays a module-level
function so workers can import it.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from mira.campaign.spec import Protocol, RunSpec
from mira.evaluate.mission import fresh_grid
from mira.run.one import run_one

MAX_CHUNK = 32


@dataclass(frozen=True)
class RunContext:
    """The part of a manifest a task needs (its maps and missions): small to ship."""

    experiment: str
    protocol: Protocol
    maps: dict
    missions: dict


@dataclass(frozen=True)
class Task:
    """A chunk of runs executed by one worker, one after the other."""

    context: RunContext
    runs: tuple[RunSpec, ...]
    measure_memory: bool = False


def run_task(task: Task) -> list[dict]:
    """Worker entry point: the records of a chunk of runs."""
    return [run_one(task.context, run, task.measure_memory) for run in task.runs]


def _bare_map(fmap: Any) -> Any:
    """The frozen map with a cache-free grid (no clearance/components arrays pickled)."""
    if not dataclasses.is_dataclass(fmap):
        return fmap
    return dataclasses.replace(fmap, grid=fresh_grid(fmap.grid))


def _context(manifest: Any, runs: Sequence[RunSpec]) -> RunContext:
    map_ids = {r.map_id for r in runs}
    mission_ids = {r.mission_id for r in runs}
    return RunContext(
        experiment=manifest.experiment, protocol=manifest.protocol,
        maps={k: _bare_map(v) for k, v in manifest.maps.items() if k in map_ids},
        missions={k: v for k, v in manifest.missions.items() if k in mission_ids},
    )


def chunk_sizes(n_runs: int, workers: int, chunk_size: int | None = None) -> list[int]:
    """Task sizes: fixed `chunk_size`, else guided (remaining / (4 x workers), at most
    MAX_CHUNK), so tasks shrink toward the end and no worker idles long at the tail."""
    sizes, left = [], n_runs
    while left > 0:
        size = chunk_size or min(MAX_CHUNK, math.ceil(left / (4 * max(1, workers))))
        size = max(1, min(size, left))
        sizes.append(size)
        left -= size
    return sizes


def make_tasks(manifest: Any, runs: Sequence[RunSpec], workers: int,
               chunk_size: int | None = None, measure_memory: bool = False) -> list[Task]:
    """Chunks of runs grouped by map and mission, each with only the context it needs."""
    ordered = sorted(runs, key=lambda r: (r.map_id, r.mission_id))
    tasks, start = [], 0
    for size in chunk_sizes(len(ordered), workers, chunk_size):
        chunk = tuple(ordered[start:start + size])
        tasks.append(Task(_context(manifest, chunk), chunk, measure_memory))
        start += size
    return tasks
