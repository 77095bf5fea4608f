"""The one deadline rule: a planner that overran its deadline is a `timeout`, whatever it is.

Built-in planners, Python plug-ins, JSON Lines programs and the OMPL adapter all come through
`evaluate_mission`, which applies `settle` to what the timed call returned. A run whose wall
time passed the deadline gets status `timeout` and failure reason `deadline` (so it is never
validated and its PAR-2 is factor x deadline, `util.protocol.par2`), even when the planner
claimed `ok` or `failed` after the deadline. `error` stays what the runner records for a
planner that raised (a crash, a protocol fault): the rule never makes or hides one.
"""

from __future__ import annotations

import dataclasses

from mira.planners.base import REASON_DEADLINE, STATUS_ERROR, STATUS_TIMEOUT, MissionResult


def overran(wall_time_s: float, deadline_s: float) -> bool:
    """True when the timed call took longer than the deadline."""
    return float(wall_time_s) > float(deadline_s)


def settle(result: MissionResult, wall_time_s: float, deadline_s: float) -> MissionResult:
    """`result` with the deadline rule applied (a new result only when the status changes)."""
    if result.status in (STATUS_TIMEOUT, STATUS_ERROR) or not overran(wall_time_s, deadline_s):
        return result
    claimed = {"claimed_status": result.status}
    return dataclasses.replace(result, status=STATUS_TIMEOUT, failure_reason=REASON_DEADLINE,
                               diagnostics={**result.diagnostics, **claimed})
