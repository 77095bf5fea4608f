"""The planner contract: what every planner receives and returns.

Planners never validate themselves, never write records and never know which experiment
they are in (the OMPL split): they get a grid, ordered poses, an RNG, a budget and a
deadline, and return a `MissionResult`.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, make_dataclass
from typing import ClassVar, Protocol

import numpy as np

from mira.grid.occupancy import OccupancyGrid
from mira.util.protocol import (  # noqa: F401  (the contract's vocabulary, one home)
    COUNTER_FIELDS,
    DEFAULT_PROFILE,
    REASON_CEILING,
    REASON_CEILING_EXHAUSTED,
    REASON_DEADLINE,
    REASON_ITERATION_LIMIT,
    REASON_LOCAL_MINIMUM,
    REASON_NO_PATH,
    REASON_UNREACHABLE,
    STATUS_ERROR,
    STATUS_FAILED,
    STATUS_OK,
    STATUS_TIMEOUT,
    STATUSES,
    TIME_PHASES,
)


@dataclass(frozen=True)
class Budget:
    """Resource limits for one mission run: the resident-node ceiling (None = no ceiling)."""

    node_ceiling: int | None = None


@dataclass(frozen=True)
class MapUpdate:
    """Cells that become obstacles before leg `before_leg` (0-based) is planned (a closure)."""

    before_leg: int
    cells: np.ndarray
    name: str = "closure"


Counters = make_dataclass("Counters", [(n, int, 0) for n in COUNTER_FIELDS])
Counters.__doc__ = ("Work counters summed over the mission (resident max is a maximum, edges "
                    "are final); the names are util.protocol.COUNTER_FIELDS.")

TimeBreakdown = make_dataclass("TimeBreakdown", [(n, float, 0.0) for n in TIME_PHASES])
TimeBreakdown.__doc__ = ("Seconds spent per phase (the parts of the planner's end-to-end "
                         "time); the names are util.protocol.TIME_PHASES.")


@dataclass
class LegResult:
    """One leg (q_{j-1} -> q_j): delivered waypoints after post-processing, or a failure."""

    success: bool
    waypoints: np.ndarray
    length: float
    raw_length: float = float("nan")
    failure_reason: str | None = None
    collision_checks: int = 0
    search_expansions: int = 0
    nodes_added: int = 0
    time_s: float = 0.0
    diagnostics: dict[str, float | int | str | bool] = field(default_factory=dict)


@dataclass
class MissionResult:
    """What a planner returns for an ordered mission."""

    status: str
    failure_reason: str | None
    legs: list[LegResult]
    counters: Counters
    times: TimeBreakdown
    diagnostics: dict[str, float | int | str | bool] = field(default_factory=dict)
    events: list[dict] = field(default_factory=list)
    """Map-update events handled during the run (Exp.5), one flat dict each."""
    artifacts: object | None = field(default=None, repr=False)
    """Planner internals for figures (e.g. the final roadmap); never written to records."""

    @property
    def success(self) -> bool:
        """True when every leg returned a path and the run finished in time."""
        return self.status == STATUS_OK

    @property
    def legs_completed(self) -> int:
        """Number of legs that returned a path."""
        return sum(1 for leg in self.legs if leg.success)

    def counters_dict(self) -> dict[str, int]:
        """Counters as a plain dict."""
        return asdict(self.counters)


class Planner(Protocol):
    """The interface every registered planner implements.

    Capabilities are declared, not inferred: `honours_ceiling` says a resident-node ceiling
    binds the planner (the registry records no ceiling for the others), `accepts_updates`
    says it can take map updates (closures) between legs, and `delivers_shortcut` (default
    True) that its legs are fixed points of the common shortcut (A*'s `grid` profile delivers
    the raw grid path instead), and `reproducible` (default True) that the same seed gives the
    same result (OMPL's time-limited optimisers declare False). Every planner takes the `updates`
    argument; one that does not accept updates raises ValueError for a non-empty sequence
    (`check_updates`). A planner may define `prepare()`: the evaluation calls it before the
    run's clock starts (an external program's start-up, like `warm_up()` for ours).
    """

    name: str
    profile: str
    honours_ceiling: ClassVar[bool]
    accepts_updates: ClassVar[bool]

    def plan_mission(
        self,
        grid: OccupancyGrid,
        poses: np.ndarray,
        rng: np.random.Generator,
        budget: Budget,
        deadline: float,
        updates: Sequence[MapUpdate] = (),
    ) -> MissionResult:
        """Plan every leg of `poses` in order; `deadline` is an absolute `time.perf_counter()`;
        `updates` close cells before the legs they name."""
        ...


def check_updates(planner: Planner, updates: Sequence[MapUpdate]) -> None:
    """ValueError when `updates` is non-empty and the planner does not accept map updates."""
    if len(updates) and not planner.accepts_updates:
        raise ValueError(f"planner '{planner.name}' does not accept map updates "
                         f"({len(updates)} given)")


def past(deadline: float) -> bool:
    """True once the cooperative deadline has passed."""
    return time.perf_counter() >= deadline


def failed_leg(reason: str, time_s: float = 0.0, **diagnostics) -> LegResult:
    """A leg that returned no path."""
    return LegResult(
        success=False,
        waypoints=np.empty((0, 2), dtype=np.int64),
        length=float("nan"),
        failure_reason=reason,
        time_s=time_s,
        diagnostics=dict(diagnostics),
    )


def run_legs(n_legs: int, deadline: float,
             plan_leg: Callable[[int], tuple[LegResult, bool]]) -> tuple[list[LegResult], bool]:
    """The shared leg loop: plan legs 0..n_legs-1 in order (later legs go on after a failed
    one), stopping when the deadline passes before a leg or `plan_leg(j)` reports it passed.

    Returns (legs, timed_out).
    """
    legs: list[LegResult] = []
    for j in range(n_legs):
        if past(deadline):
            return legs, True
        leg, timed_out = plan_leg(j)
        legs.append(leg)
        if timed_out:
            return legs, True
    return legs, False


def mission_status(legs: list[LegResult], n_legs: int, timed_out: bool) -> tuple[str, str | None]:
    """Status and failure reason of a mission from its legs."""
    if timed_out:
        return STATUS_TIMEOUT, REASON_DEADLINE
    if len(legs) == n_legs and all(leg.success for leg in legs):
        return STATUS_OK, None
    reasons = [leg.failure_reason for leg in legs if not leg.success and leg.failure_reason]
    return STATUS_FAILED, (reasons[0] if reasons else REASON_NO_PATH)
