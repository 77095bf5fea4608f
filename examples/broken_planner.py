"""A deliberately broken plug-in, for the conformance kit: grid A* and the common shortcut,
but every leg stops one cell short of its goal, so
`mira check-planner examples/broken_planner.py:ShortPlanner` fails the rule `legs`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from mira.planners.base import REASON_NO_PATH, LegResult, failed_leg
from mira.planners.geometry.astar_grid import astar
from mira.planners.geometry.collision import polyline_length
from mira.planners.geometry.shortcut import shortcut_path
from mira.planners.legwise import LegwisePlanner, Mission


@dataclass
class ShortPlanner(LegwisePlanner):
    """Grid A* legs whose last waypoint is moved one cell back towards the start (the bug)."""

    name = "short"
    profile = "default"
    honours_ceiling: ClassVar[bool] = False
    accepts_updates: ClassVar[bool] = False

    def _leg(self, m: Mission, state: None, j: int) -> tuple[LegResult, bool]:
        s, t = m.ends(j)
        res = astar(m.grid.free, tuple(s), tuple(t))
        if not res.found:
            return failed_leg(REASON_NO_PATH), False
        path, checks = shortcut_path(m.grid, res.cells)
        end = path[-1] - np.sign(path[-1] - path[-2])
        path = np.vstack([path[:-1], end]).astype(np.int64)
        return LegResult(True, path, polyline_length(path), collision_checks=checks), False
