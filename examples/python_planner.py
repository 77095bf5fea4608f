"""An example plug-in planner class: a straight segment per leg when it is free, else grid A*
and the common shortcut; it shows the contract a plug-in follows (mira/planners/base.py).

Name it in a definition as `{name: direct, entry: "python_planner:DirectPlanner"}` (the module
is imported from the definition's folder) or run it once with
`mira plan MAP --poses "r,c;r,c" --algorithm python_planner:DirectPlanner`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from mira.planners.base import REASON_NO_PATH, LegResult, failed_leg
from mira.planners.geometry.astar_grid import astar
from mira.planners.geometry.collision import polyline_length, segment_free
from mira.planners.geometry.shortcut import shortcut_path
from mira.planners.legwise import LegwisePlanner, Mission


@dataclass
class DirectPlanner(LegwisePlanner):
    """Straight segment when free, else grid A* (only with `fallback`), then the shortcut."""

    fallback: bool = True
    """Plan a grid A* leg when the straight segment is blocked (a parameter: overridable)."""
    name = "direct"  # the registry sets name and profile; class attributes, not parameters
    profile = "default"
    honours_ceiling: ClassVar[bool] = False
    accepts_updates: ClassVar[bool] = False
    profiles: ClassVar[dict[str, dict]] = {"straight-only": {"fallback": False}}

    def _leg(self, m: Mission, state: None, j: int) -> tuple[LegResult, bool]:
        s, t = m.ends(j)
        m.counters.collision_checks += 1
        if segment_free(m.grid.free, int(s[0]), int(s[1]), int(t[0]), int(t[1])):
            path = np.array([s, t], dtype=np.int64)
            return LegResult(True, path, polyline_length(path), collision_checks=1), False
        if not self.fallback:
            return failed_leg(REASON_NO_PATH), False
        res = astar(m.grid.free, tuple(s), tuple(t))
        m.counters.search_expansions += res.expansions
        if not res.found:
            return failed_leg(REASON_NO_PATH), False
        path, checks = shortcut_path(m.grid, res.cells)
        m.counters.collision_checks += checks
        return LegResult(True, path, polyline_length(path), raw_length=res.length,
                         collision_checks=checks + 1, search_expansions=res.expansions), False
