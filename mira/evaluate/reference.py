"""The A* reference: per-leg optimal grid length and its shortcut length, outside any timer."""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from mira.grid.occupancy import OccupancyGrid
from mira.planners.geometry.astar_grid import astar
from mira.planners.geometry.collision import polyline_length
from mira.planners.geometry.shortcut import shortcut_path


@dataclass(frozen=True)
class ReferenceLeg:
    """Reference for one leg: shortcut A* length and the optimal 8-connected grid length."""

    length: float
    grid_length: float

    @property
    def reachable(self) -> bool:
        """True when the leg has a grid path."""
        return math.isfinite(self.grid_length)


_CACHE: OrderedDict[tuple[str, bytes], list[ReferenceLeg]] = OrderedDict()
_CACHE_SIZE = 4096


def reference_legs(grid: OccupancyGrid, poses: np.ndarray) -> list[ReferenceLeg]:
    """Reference lengths of every leg of a mission (inf where a leg is unreachable).

    Deterministic in (grid content, poses), so results are cached per process: a campaign
    runs each mission under many algorithms and seeds.
    """
    poses = np.ascontiguousarray(np.asarray(poses, dtype=np.int64).reshape(-1, 2))
    key = (grid.digest(), poses.tobytes())
    hit = _CACHE.get(key)
    if hit is not None:
        _CACHE.move_to_end(key)
        return list(hit)
    legs = _reference_legs(grid, poses)
    _CACHE[key] = legs
    if len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)
    return list(legs)


def _reference_legs(grid: OccupancyGrid, poses: np.ndarray) -> list[ReferenceLeg]:
    out: list[ReferenceLeg] = []
    for a, b in zip(poses[:-1], poses[1:], strict=True):
        res = astar(grid.free, tuple(a), tuple(b))
        if not res.found:
            out.append(ReferenceLeg(math.inf, math.inf))
            continue
        cells, _ = shortcut_path(grid, res.cells)
        out.append(ReferenceLeg(polyline_length(cells), res.length))
    return out
