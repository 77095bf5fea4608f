"""The words records, planners and analyses share: run statuses, failure reasons, profiles.

One home for each: planners return them, records store them, analyses read them.
"""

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
