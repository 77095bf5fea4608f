"""Protocol defaults used when no frozen manifest says otherwise (the paper's values)."""

DEADLINE_S = 60.0
"""Per-mission wall-clock deadline, seconds."""

PAR_FACTOR = 2.0
"""PAR-2: a non-validated run scores PAR_FACTOR x DEADLINE_S."""
