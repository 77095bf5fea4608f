"""The paper's headline numbers for the development campaigns (Exp.1-6, 8), as data.

Source: spec experiments.md section 3 (the paper's Results); designs from experiments/exp*.yaml.
Each ``Headline`` says where our value is found: a frame of the analysis (``summary``,
``pairwise``, ``nodes_by_query``, ``friedman``), filters on its columns (a tuple value means
"any of"), a column, and a reduction over the matching rows (``only``: exactly one row; ``min``,
``max``, ``mean``; ``growth_pct``: 100 (last - first) / first over two rows in table order).
Algorithm keys are the record names; paired differences are MIRA - baseline.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from mira.analysis.labels import (
    DEV_LABELS,  # noqa: F401 (published_dev.DEV_LABELS)
    label,  # noqa: F401 (published_dev.label)
)


@dataclass(frozen=True)
class Headline:
    """One paper number and where ours is: frame, row filters, column and reduction."""

    item: str
    who: str
    scope: str
    value: float
    frame: str
    column: str
    where: Mapping[str, Any] = field(default_factory=dict)
    reduce: str = "only"


def _scope(condition: str | tuple[str, ...] | None) -> str:
    """A condition filter as display text."""
    if condition is None:
        return "all conditions"
    return condition if isinstance(condition, str) else " / ".join(condition)


def at(item: str, alg: str, condition: str | tuple[str, ...] | None, column: str,
       value: float, reduce: str = "only", **where: Any) -> Headline:
    """A summary-table number of one algorithm (at a condition, or reduced over several)."""
    filters: dict[str, Any] = {"algorithm": alg, **where}
    if condition is not None:
        filters["condition"] = condition
    return Headline(item, label(alg), _scope(condition), value, "summary", column, filters,
                    reduce)


def paired(item: str, endpoint: str, baseline: str, condition: str | tuple[str, ...] | None,
           column: str, value: float, reduce: str = "only",
           mira: str = "mira-prm") -> Headline:
    """A pairwise-table number (``diff``, ``relative_pct``, ``p_wilcoxon_holm``, ...)."""
    filters: dict[str, Any] = {"endpoint": endpoint, "baseline": baseline}
    if condition is not None:
        filters["condition"] = condition
    return Headline(item, f"{label(mira)} - {label(baseline)}", _scope(condition), value,
                    "pairwise", column, filters, reduce)


# --------------------------------------------------------------------------------------- Exp.1

EXP1_CONDITIONS = ("targets-2", "targets-4", "targets-6", "targets-8")
EXP1_ALGORITHMS = ("mira-prm", "prm", "prm-star", "prm-rebuild", "hg-prm", "le-hg-prm", "astar")
EXP1_UNITS_PER_CONDITION = 150
"""3 maps x 50 missions per target count."""

_EXP1_MIRA_TIME = (0.05699, 0.06047, 0.06490, 0.06938)
_EXP1_REBUILD_TIME = (0.07429, 0.14729, 0.22124, 0.29625)
_EXP1_ENDS = (EXP1_CONDITIONS[0], EXP1_CONDITIONS[-1])

EXP1_HEADLINES: tuple[Headline, ...] = (
    *(at("success %", "mira-prm", c, "success_pct", 100.0) for c in EXP1_CONDITIONS),
    *(at("robust %", "mira-prm", c, "robust_pct", 100.0) for c in EXP1_CONDITIONS),
    *(at("time s", "mira-prm", c, "time_s", v)
      for c, v in zip(EXP1_CONDITIONS, _EXP1_MIRA_TIME, strict=True)),
    at("time growth 2 -> 8 targets %", "mira-prm", _EXP1_ENDS, "time_s", 21.7, "growth_pct"),
    at("ratio (min over counts)", "mira-prm", None, "ratio", 1.01334, "min"),
    at("ratio (max over counts)", "mira-prm", None, "ratio", 1.01612, "max"),
    *(at("time s", "prm-rebuild", c, "time_s", v)
      for c, v in zip(EXP1_CONDITIONS, _EXP1_REBUILD_TIME, strict=True)),
    at("time growth 2 -> 8 targets %", "prm-rebuild", _EXP1_ENDS, "time_s", 298.8,
       "growth_pct"),
    at("robust %", "prm-rebuild", "targets-2", "robust_pct", 96.67),
    at("robust %", "prm-rebuild", "targets-8", "robust_pct", 84.00),
    at("time s (min over counts)", "prm", None, "time_s", 0.03753, "min"),
    at("time s (max over counts)", "prm", None, "time_s", 0.04040, "max"),
    at("ratio (min over counts)", "prm", None, "ratio", 1.04933, "min"),
    at("ratio (max over counts)", "prm", None, "ratio", 1.05639, "max"),
)
"""Exp.1 (the paper also says MIRA is faster than PRM* and LE-HG-PRM at every count)."""

# --------------------------------------------------------------------------------------- Exp.2

EXP2_CONDITIONS = ("patrol-n70",)
EXP2_ALGORITHMS = ("mira-prm", "feedback-only", "mission-only", "prm")
EXP2_QUERIES = 48
_EXP2_MIRA_NODES = (19.27, 10.78, 9.17, 3.56, 1.74, 0.48)

EXP2_HEADLINES: tuple[Headline, ...] = (
    at("success %", "mira-prm", None, "success_pct", 100.0),
    at("robust %", "mira-prm", None, "robust_pct", 100.0),
    at("success %", "feedback-only", None, "success_pct", 99.31),
    at("success %", "mission-only", None, "success_pct", 97.22),
    at("success %", "prm", None, "success_pct", 78.47),
    at("successful mission-seeds (of 144)", "feedback-only", None, "successes", 143),
    at("successful mission-seeds (of 144)", "mission-only", None, "successes", 140),
    at("successful mission-seeds (of 144)", "prm", None, "successes", 113),
    at("online time s", "mira-prm", None, "time_s", 0.08207),
    at("online time s", "feedback-only", None, "time_s", 0.08088),
    paired("online time difference s", "time", "feedback-only", None, "diff", 0.00118),
    paired("online time Holm p", "time", "feedback-only", None, "p_wilcoxon_holm", 0.06397),
    at("ratio", "mira-prm", None, "ratio", 1.09265),
    at("ratio", "feedback-only", None, "ratio", 1.13134),
    paired("ratio paired difference", "ratio", "feedback-only", None, "diff", -0.03963),
    paired("ratio Holm p", "ratio", "feedback-only", None, "p_wilcoxon_holm", 0.00977),
    *(Headline("nodes added at query", "MIRA-PRM", f"query {q}", v, "nodes_by_query",
               "nodes_added", {"algorithm": "mira-prm", "query": q})
      for q, v in enumerate(_EXP2_MIRA_NODES, start=1)),
    Headline("nodes added (max over queries 7-48)", "MIRA-PRM", "queries 7-48", 0.0,
             "nodes_by_query", "nodes_added",
             {"algorithm": "mira-prm", "query": tuple(range(7, EXP2_QUERIES + 1))}, "max"),
)

# --------------------------------------------------------------------------------------- Exp.3

EXP3_CEILINGS = (40, 70, 100, 150, 250, 400)
EXP3_CONDITIONS = tuple(f"ceiling-{n}" for n in EXP3_CEILINGS)
EXP3_ALGORITHMS = ("mira-prm", "prm", "prm-star", "mission-static", "structure-prm", "hg-prm",
                   "le-hg-prm")
EXP3_CEILING_EXEMPT = ("hg-prm", "le-hg-prm")

EXP3_HEADLINES: tuple[Headline, ...] = (
    at("success %", "mira-prm", "ceiling-40", "success_pct", 97.67),
    at("successes (of 600)", "mira-prm", "ceiling-40", "successes", 586),
    at("robust %", "mira-prm", "ceiling-40", "robust_pct", 76.00),
    at("success %", "prm", "ceiling-40", "success_pct", 67.17),
    at("success %", "prm-star", "ceiling-40", "success_pct", 86.50),
    at("success %", "mission-static", "ceiling-40", "success_pct", 83.17),
    at("success %", "structure-prm", "ceiling-40", "success_pct", 82.67),
    paired("success difference pp", "success", "prm", "ceiling-40", "diff", 30.50),
    paired("success Holm p", "success", "prm", "ceiling-40", "p_wilcoxon_holm", 3.49e-8),
    paired("success difference pp", "success", "prm-star", "ceiling-40", "diff", 11.17),
    paired("success Holm p", "success", "prm-star", "ceiling-40", "p_wilcoxon_holm", 8.54e-6),
    at("success %", "mira-prm", "ceiling-70", "success_pct", 99.33),
    *(at("success %", "mira-prm", c, "success_pct", 100.0) for c in EXP3_CONDITIONS[2:]),
    at("ratio", "mira-prm", "ceiling-40", "ratio", 1.32522),
    at("ratio", "mira-prm", "ceiling-400", "ratio", 1.03463),
    at("time s", "mira-prm", "ceiling-40", "time_s", 0.04553),
    at("time s", "mira-prm", "ceiling-400", "time_s", 0.06807),
    at("success %", "prm", "ceiling-400", "success_pct", 99.33),
    at("ratio", "prm", "ceiling-40", "ratio", 1.58888),
    at("ratio", "prm", "ceiling-400", "ratio", 1.08928),
    at("ratio (validated seeds, any mission)", "prm", "ceiling-40", "ratio_any_seed", 1.58888),
    at("ratio (validated seeds, any mission)", "prm", "ceiling-400", "ratio_any_seed", 1.08928),
)
"""Exp.3 (the paper also says PRM is faster than MIRA-PRM at every budget)."""

# --------------------------------------------------------------------------------------- Exp.4

EXP4_CONDITIONS = ("clustered", "distributed", "cross-zone", "alternating")
EXP4_ALGORITHMS = ("mira-prm", "prm", "prm-star", "hg-prm", "le-hg-prm", "astar")
_EXP4_MIRA = {"clustered": (0.05970, 1.01634), "cross-zone": (0.05900, 1.01896),
              "alternating": (0.06416, 1.02005), "distributed": (0.06559, 1.02087)}

EXP4_HEADLINES: tuple[Headline, ...] = (
    Headline("success % (min, all but HG-PRM)", "all but HG-PRM", "all patterns", 100.0,
             "summary", "success_pct",
             {"algorithm": tuple(a for a in EXP4_ALGORITHMS if a != "hg-prm")}, "min"),
    *(at("time s", "mira-prm", c, "time_s", t) for c, (t, _) in _EXP4_MIRA.items()),
    *(at("ratio", "mira-prm", c, "ratio", r) for c, (_, r) in _EXP4_MIRA.items()),
    at("time s (min over patterns)", "prm", None, "time_s", 0.03354, "min"),
    at("time s (max over patterns)", "prm", None, "time_s", 0.03524, "max"),
    at("ratio (min over patterns)", "prm", None, "ratio", 1.04656, "min"),
    at("ratio (max over patterns)", "prm", None, "ratio", 1.06137, "max"),
    Headline("path-ratio Holm p (max, roadmap comparators)", "MIRA-PRM - PRM/PRM*/HG/LE-HG",
             "all patterns", 3.56e-14, "pairwise", "p_wilcoxon_holm",
             {"endpoint": "ratio", "baseline": ("prm", "prm-star", "hg-prm", "le-hg-prm")},
             "max"),
)
"""Exp.4 (the paper: HG-PRM has a small failure rate, on distributed only)."""

# --------------------------------------------------------------------------------------- Exp.5

EXP5_CONDITIONS = ("gate-lower", "gate-upper", "pcs-aisle")
EXP5_METHODS = ("local-repair", "full-rebuild")
EXP5_PROFILES: dict[str, str] = {"paper": "local-repair", "default": "local-repair",
                                 "local-repair": "local-repair", "full-rebuild": "full-rebuild"}
"""Record profile -> method (the paper and default profiles repair locally)."""

_LOCAL, _REBUILD = "local-repair", "full-rebuild"
_EXP5 = {  # closure: (time local, time rebuild, time %, nodes local, nodes %, event penalty)
    "gate-lower": (0.01311, 0.06529, -79.9, 24.96, -94.1, 0.01523),
    "gate-upper": (0.01259, 0.06254, -79.9, 23.96, -94.3, 0.01264),
    "pcs-aisle": (0.01029, 0.05693, -81.9, 38.69, -90.8, 0.01031),
}


def _exp5_rows(c: str, v: tuple[float, ...]) -> tuple[Headline, ...]:
    """The Exp.5 numbers of one closure event."""
    t_loc, t_reb, t_pct, n_loc, n_pct, pen = v
    return (
        at("success %", _LOCAL, c, "success_pct", 100.0),
        at("success %", _REBUILD, c, "success_pct", 100.0),
        at("event time s", _LOCAL, c, "event_time_s", t_loc),
        at("event time s", _REBUILD, c, "event_time_s", t_reb),
        paired("event time change %", "event_time", _REBUILD, c, "relative_pct", t_pct,
               mira=_LOCAL),
        at("event nodes added", _LOCAL, c, "event_nodes_added", n_loc),
        at("event nodes added", _REBUILD, c, "event_nodes_added", 420.0),
        paired("event nodes added change %", "event_nodes", _REBUILD, c, "relative_pct", n_pct,
               mira=_LOCAL),
        paired("event-level ratio penalty", "event_ratio", _REBUILD, c, "diff", pen,
               mira=_LOCAL),
    )


EXP5_HEADLINES: tuple[Headline, ...] = (
    *(h for c, v in _EXP5.items() for h in _exp5_rows(c, v)),
    paired("post-change ratio penalty (min)", "post_ratio", _REBUILD, None, "diff", 0.00510,
           "min", mira=_LOCAL),
    paired("post-change ratio penalty (max)", "post_ratio", _REBUILD, None, "diff", 0.00940,
           "max", mira=_LOCAL),
)
"""Exp.5 (the paper: the PCS-aisle post-change penalty is not significant)."""

# --------------------------------------------------------------------------------------- Exp.6

CUMULATIVE, LOO = "cumulative", "leave-one-out"
EXP6_ROWS: tuple[tuple[str, str, str], ...] = (
    (CUMULATIVE, "uniform-prm", "Uniform-PRM"),
    (CUMULATIVE, "structure-prm", "+structure"),
    (CUMULATIVE, "cum-structure-inspection", "+inspection"),
    (CUMULATIVE, "mission-static", "+mission flow"),
    (CUMULATIVE, "mira-prm", "Full (MIRA-PRM)"),
    (LOO, "mira-prm", "Full (LOO reference)"),
    (LOO, "loo-structure", "-structure"),
    (LOO, "loo-mission-flow", "-mission flow"),
    (LOO, "loo-inspection", "-inspection"),
    (LOO, "loo-feedback", "-feedback"),
)
"""The 10 labelled Exp.6 rows: (condition, algorithm, the paper's row label)."""

EXP6_CONDITIONS = (CUMULATIVE, LOO)

EXP6_HEADLINES: tuple[Headline, ...] = (
    at("success %", "uniform-prm", CUMULATIVE, "success_pct", 97.50),
    at("robust %", "uniform-prm", CUMULATIVE, "robust_pct", 72.00),
    at("time s", "uniform-prm", CUMULATIVE, "time_s", 0.03104),
    at("ratio", "uniform-prm", CUMULATIVE, "ratio", 1.14679),
    at("nodes added", "uniform-prm", CUMULATIVE, "nodes_added", 0.0),
    at("collision checks", "uniform-prm", CUMULATIVE, "collision_checks", 1167.0),
    at("robust %", "structure-prm", CUMULATIVE, "robust_pct", 100.0),
    at("ratio", "structure-prm", CUMULATIVE, "ratio", 1.09218),
    at("ratio", "cum-structure-inspection", CUMULATIVE, "ratio", 1.11428),
    at("ratio", "mission-static", CUMULATIVE, "ratio", 1.05370),
    at("ratio", "mira-prm", CUMULATIVE, "ratio", 1.04190),
    at("time s", "mira-prm", CUMULATIVE, "time_s", 0.05813),
    at("nodes added", "mira-prm", CUMULATIVE, "nodes_added", 15.44),
    at("collision checks", "mira-prm", CUMULATIVE, "collision_checks", 1933.0),
    at("ratio", "loo-structure", LOO, "ratio", 1.04563),
    at("ratio", "loo-mission-flow", LOO, "ratio", 1.04859),
    at("ratio", "loo-feedback", LOO, "ratio", 1.05370),
    at("ratio", "loo-inspection", LOO, "ratio", 1.03808),
)
"""Exp.6 (the paper: every LOO ratio contrast is Holm-significant)."""

# --------------------------------------------------------------------------------------- Exp.8

EXP8_LEVELS: dict[str, tuple[float, ...]] = {
    "eps": (0.05, 0.10, 0.15, 0.25, 0.35), "tau0": (0.20, 0.275, 0.35, 0.425, 0.50),
    "w_m": (0.34, 0.44, 0.54, 0.64, 0.74), "B_max": (60, 70, 80, 90, 100),
}
"""Exp.8 factors and their five levels, in the paper's factor order."""

EXP8_DEFAULTS: dict[str, float] = {"eps": 0.15, "tau0": 0.35, "w_m": 0.54, "B_max": 80}
"""The default (middle) level of each factor."""

_ALL = {"algorithm": "mira-prm"}
EXP8_HEADLINES: tuple[Headline, ...] = (
    Headline("success % (min over levels)", "MIRA-PRM", "all levels", 100.0, "summary",
             "success_pct", _ALL, "min"),
    Headline("time s (min over levels)", "MIRA-PRM", "all levels", 0.05922, "summary",
             "time_s", _ALL, "min"),
    Headline("time s (max over levels)", "MIRA-PRM", "all levels", 0.06202, "summary",
             "time_s", _ALL, "max"),
    Headline("ratio (min over levels)", "MIRA-PRM", "all levels", 1.02663, "summary", "ratio",
             _ALL, "min"),
    Headline("ratio (max over levels)", "MIRA-PRM", "all levels", 1.03594, "summary", "ratio",
             _ALL, "max"),
    Headline("nodes added (min over levels)", "MIRA-PRM", "all levels", 52.53, "summary",
             "nodes_added", _ALL, "min"),
    Headline("nodes added (max over levels)", "MIRA-PRM", "all levels", 79.63, "summary",
             "nodes_added", _ALL, "max"),
    Headline("ratio at the default", "MIRA-PRM", "default levels", 1.02848, "summary", "ratio",
             {**_ALL, "default": True}, "mean"),
    Headline("nodes added at the default", "MIRA-PRM", "default levels", 76.88, "summary",
             "nodes_added", {**_ALL, "default": True}, "mean"),
    *(Headline("ratio Friedman Holm p", "MIRA-PRM", f, p, "friedman", "p_holm",
               {"factor": f, "endpoint": "ratio"})
      for f, p in (("eps", 0.205), ("tau0", 0.0126), ("w_m", 1.68e-8), ("B_max", 0.00288))),
)
"""Exp.8 (the paper: time and nodes added differ across the levels of all 4 factors)."""
