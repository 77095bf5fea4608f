"""Display names of algorithms, variants and methods, in the paper's spelling (tables and
figures of every analysis; a name not listed shows as it is recorded)."""

from __future__ import annotations

LABELS: dict[str, str] = {
    "mira-prm": "MIRA-PRM", "prm": "PRM", "prm-star": "PRM*", "le-hg-prm": "LE-HG-PRM",
    "hg-prm": "HG-PRM", "prm-rebuild": "PRM-Rebuild", "rrt": "RRT", "rrt-star": "RRT*",
    "mmd-rrt": "MMD-RRT", "astar": "A*", "iapf": "IAPF",
}
"""Display names of the algorithms, in the paper's spelling."""

DEV_LABELS: dict[str, str] = {
    "feedback-only": "Feedback-only", "mission-only": "Mission-only",
    "mission-static": "Mission-static", "structure-prm": "Structure-PRM",
    "uniform-prm": "Uniform-PRM", "cum-structure-inspection": "+S+I",
    "loo-structure": "LOO-structure", "loo-mission-flow": "LOO-mission flow",
    "loo-inspection": "LOO-inspection", "loo-feedback": "LOO-feedback",
    "local-repair": "Local repair", "full-rebuild": "Full rebuild",
}
"""Display names of the development variants and Exp.5 methods."""



TABLE_ORDER = ("mira-prm", "prm", "prm-star", "le-hg-prm", "hg-prm", "rrt", "rrt-star", "mmd-rrt",
               "prm-rebuild", "astar", "iapf")
"""The order of algorithms in per-algorithm tables (the paper's Table S1 rows); others follow,
sorted."""


def paper_label(algorithm: str) -> str:
    """The paper's name of an algorithm (the record name when unknown)."""
    return LABELS.get(algorithm, algorithm)


def label(name: str) -> str:
    """The display name of an algorithm, variant or method (the record name when unknown).

    A method ``algorithm:profile`` (a non-default profile compared beside the default) is
    ``Name (profile)``.
    """
    if ":" in name:
        base, profile = name.split(":", 1)
        return f"{label(base)} ({profile})"
    return DEV_LABELS.get(name, paper_label(name))
