"""The protocol's rules, one home each: the deadline, PAR factor and bootstrap defaults, the
PAR-2 score, what "validated" and "within the ceiling" mean, the run statuses and failure
reasons, the counter and time-phase names, the profile names.

Planners return these words, evaluation and records apply these rules, the results check and
the analyses read them; nothing else restates them. It sits at the bottom (imports nothing of
MIRA), so every layer can use it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

DEADLINE_S = 60.0
"""Per-mission wall-clock deadline, seconds (the paper's; a manifest's protocol may differ)."""

PAR_FACTOR = 2.0
"""PAR-2: a non-validated run scores PAR_FACTOR x the deadline."""

RESAMPLES = 20_000
"""Map-cluster bootstrap resamples of the analyses (the paper's; a manifest may set its own)."""

COUNTER_FIELDS = ("nodes_initial", "nodes_added", "nodes_resident_max", "edges",
                  "collision_checks", "search_expansions", "refine_rounds")
"""The work counters every planner reports (planners.base.Counters) and every record holds."""

TIME_PHASES = ("priors", "sampling", "connection", "queries", "refinement", "post")
"""The phases of a planner's time breakdown (planners.base.TimeBreakdown; records: t_<phase>)."""


def par2(wall_time_s: Any, validated: Any, deadline_s: float = DEADLINE_S,
         par_factor: float = PAR_FACTOR) -> Any:
    """PAR-2: the wall time of a validated run, else par_factor x the deadline.

    The one home of the score: evaluation (hence records and `mira plan --json`), the results
    check and the analyses all call it. Scalars give a float, arrays an array.
    """
    out = np.where(np.asarray(validated, dtype=bool), np.asarray(wall_time_s, dtype=float),
                   par_factor * deadline_s)
    return float(out) if out.ndim == 0 else out


def within_ceiling(nodes_resident_max: int | None, node_ceiling: int | None) -> bool:
    """The run kept at most `node_ceiling` nodes resident (always, without a ceiling: the
    ceiling-exempt planners record none, `PlannerSpec.bound_ceiling`)."""
    return node_ceiling is None or (nodes_resident_max is not None
                                    and nodes_resident_max <= node_ceiling)


def is_validated(success: bool, valid: bool, wall_time_s: float, deadline_s: float,
                 in_ceiling: bool) -> bool:
    """A validated run: the planner reported success, the independent validator found nothing,
    it answered within the deadline and it stayed within the ceiling."""
    return bool(success and valid and wall_time_s <= deadline_s and in_ceiling)


STATUS_OK = "ok"
STATUS_FAILED = "failed"
STATUS_TIMEOUT = "timeout"
STATUS_ERROR = "error"
STATUSES = (STATUS_OK, STATUS_FAILED, STATUS_TIMEOUT, STATUS_ERROR)

DEFAULT_PROFILE = "default"
"""The name of every registered algorithm's default profile."""
PAPER_PROFILE = "paper"
"""MIRA-PRM's reading of the paper (Exp.1-9 use it); an analysis names it by the bare
algorithm when the records hold it beside other profiles."""

REASON_NO_PATH = "no_path"
REASON_DEADLINE = "deadline"
REASON_CEILING = "ceiling_below_endpoints"
REASON_LOCAL_MINIMUM = "local_minimum"
REASON_ITERATION_LIMIT = "iteration_limit"
REASON_CEILING_EXHAUSTED = "ceiling_exhausted"
"""The node budget (the resident ceiling, or the profile's own cap without one) is spent."""
REASON_UNREACHABLE = "unreachable"
"""The grid holds no path between the leg's poses (proven by a grid search)."""
