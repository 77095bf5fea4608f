"""A plug-in planner that allocates known amounts, for the memory tests (tests/run/test_memory.py).

During the call it allocates and touches `churn_mib` MiB and frees it again; its result keeps
`held_mib` MiB (float64 ones) under `artifacts`, with a view and a second reference of that
array, the map it planned on and the map's prepared free-cell index beside it (none of
which may be counted again). Its legs fail, so they hold no waypoints.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from mira.planners.base import REASON_NO_PATH, failed_leg
from mira.planners.legwise import LegwisePlanner
from mira.planners.prm import free_index

MIB = 2**20


@dataclass
class AllocPlanner(LegwisePlanner):
    """Allocates churn_mib MiB during the call and keeps held_mib MiB in its result."""

    held_mib: int = 3
    churn_mib: int = 48
    name = "alloc"
    profile = "default"
    honours_ceiling: ClassVar[bool] = False
    accepts_updates: ClassVar[bool] = False
    profiles: ClassVar[dict] = {"small": {"held_mib": 1, "churn_mib": 0}}

    def _start(self, m):
        if self.churn_mib:
            churn = np.ones(self.churn_mib * MIB // 8)  # written: every page resident
            churn.sum()
            del churn
        return None

    def _leg(self, m, state, j):
        return failed_leg(REASON_NO_PATH), False

    def _finish(self, m, state, result):
        kept = np.ones(self.held_mib * MIB // 8)
        result.artifacts = {"kept": kept, "view": kept[::2], "again": [kept, (kept,)],
                            "map": m.grid, "prepared": free_index(m.grid)}
