"""The leg-by-leg mission skeleton every planner shares: one home for `plan_mission`.

A planner plans an ordered mission leg by leg (legs go on after a failed one), stops when the
cooperative deadline passes, and derives the status from its legs. `LegwisePlanner` runs that
skeleton once for all of them; a planner only says what differs through four hooks:

* `_refusal(m)`: a failure reason when the mission cannot start at all (e.g. the ceiling
  cannot hold the reserved poses), before anything is built or drawn from the rng;
* `_start(m)`: per-mission setup (a persistent roadmap, a map precomputation), returned as the
  state the legs share;
* `_leg(m, state, j)`: leg j, as `(leg, timed_out)`;
* `_finish(m, state, result)`: fill counters, diagnostics, events and artifacts.

Capabilities are declared as class attributes (`honours_ceiling`, `accepts_updates`); a
planner that does not accept map updates gets a ValueError for a non-empty `updates`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from mira.grid.occupancy import OccupancyGrid
from mira.planners.base import (
    STATUS_FAILED,
    Budget,
    Counters,
    LegResult,
    MapUpdate,
    MissionResult,
    TimeBreakdown,
    check_updates,
    mission_status,
    run_legs,
)


def as_poses(poses: np.ndarray) -> np.ndarray:
    """Mission poses as an (n, 2) int64 array."""
    return np.asarray(poses, dtype=np.int64).reshape(-1, 2)


@dataclass
class Mission:
    """One `plan_mission` call: its inputs, and the counters and times its legs add to."""

    grid: OccupancyGrid
    poses: np.ndarray
    rng: np.random.Generator
    budget: Budget
    deadline: float
    updates: tuple[MapUpdate, ...] = ()
    counters: Counters = field(default_factory=Counters)
    times: TimeBreakdown = field(default_factory=TimeBreakdown)

    @property
    def n_legs(self) -> int:
        """Number of legs (poses - 1)."""
        return len(self.poses) - 1

    def ends(self, j: int) -> tuple[np.ndarray, np.ndarray]:
        """The start and goal poses of leg j."""
        return self.poses[j], self.poses[j + 1]


class LegwisePlanner:
    """Base class of the registered planners: the shared `plan_mission` skeleton."""

    honours_ceiling: ClassVar[bool] = False
    """A resident-node ceiling binds this planner (else it is ceiling-exempt)."""
    accepts_updates: ClassVar[bool] = False
    """The planner takes map updates (closures) between legs."""

    name: str
    profile: str

    def plan_mission(self, grid: OccupancyGrid, poses: np.ndarray, rng: np.random.Generator,
                     budget: Budget, deadline: float,
                     updates: Sequence[MapUpdate] = ()) -> MissionResult:
        """Plan every leg of `poses` in order before `deadline` (an absolute perf_counter)."""
        check_updates(self, updates)
        m = Mission(grid, as_poses(poses), rng, budget, deadline, tuple(updates))
        refused = self._refusal(m)
        if refused is not None:
            return MissionResult(STATUS_FAILED, refused, [], m.counters, m.times)
        state = self._start(m)
        legs, timed_out = run_legs(m.n_legs, deadline, lambda j: self._leg(m, state, j))
        status, reason = mission_status(legs, m.n_legs, timed_out)
        result = MissionResult(status, reason, legs, m.counters, m.times)
        self._finish(m, state, result)
        return result

    def _refusal(self, m: Mission) -> str | None:
        """A failure reason when the mission cannot be planned at all (default: None)."""
        return None

    def _start(self, m: Mission) -> Any:
        """Per-mission setup; the returned state is passed to every leg (default: None)."""
        return None

    def _leg(self, m: Mission, state: Any, j: int) -> tuple[LegResult, bool]:
        """Plan leg j: the leg and whether the deadline interrupted it."""
        raise NotImplementedError

    def _finish(self, m: Mission, state: Any, result: MissionResult) -> None:
        """Complete the result after the last leg (counters, diagnostics, artifacts)."""
