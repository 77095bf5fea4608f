"""The common collision-checked greedy shortcut that every planner's legs go through."""

from __future__ import annotations

import numpy as np

from mira.grid.occupancy import OccupancyGrid
from mira.planners.geometry.collision import dedupe_consecutive, greedy_shortcut


def shortcut_path(grid: OccupancyGrid, path: np.ndarray) -> tuple[np.ndarray, int]:
    """Shorten a waypoint path greedily; returns (waypoints, collision checks made)."""
    path = dedupe_consecutive(path)
    if len(path) <= 2:
        return path, 0
    out, checks = greedy_shortcut(grid.free, np.ascontiguousarray(path))
    return out, int(checks)
