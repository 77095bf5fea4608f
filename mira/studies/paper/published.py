"""The paper's headline numbers for Exp.9 (frozen holdout) and Exp.7 (Table S1), as data.

Source: spec experiments.md sections 3-4 (the paper's Results, Tables 3-4 and S1). Algorithm
keys are the record names (``algorithm`` column); `mira.analysis.labels` gives the display names.
"""

from __future__ import annotations

from dataclasses import dataclass

from mira.analysis.labels import LABELS  # noqa: F401 (published.LABELS)
from mira.analysis.labels import paper_label as label  # noqa: F401 (published.label)

FAMILY_LABELS: dict[str, str] = {"maze": "Maze", "rooms": "Rooms", "random": "Random obstacles"}
"""Display names of the Exp.9 topology families (the paper's Table 3 rows)."""


# --------------------------------------------------------------------------------------- Exp.9

EXP9_BASELINES = ("prm", "prm-star", "le-hg-prm")
"""The three Exp.9 comparators, in Table 4 order."""

EXP9_FAMILIES = ("maze", "rooms", "random")
"""Exp.9 topology families, in Table 3 order."""

EXP9_RUNS_PER_FAMILY = 48
"""Seed-level runs per family and algorithm: 4 maps x 4 missions x 3 seeds."""

EXP9_SUCCESS_BY_FAMILY: dict[str, dict[str, int]] = {
    "maze": {"mira-prm": 2, "prm": 0, "prm-star": 0, "le-hg-prm": 0},
    "rooms": {"mira-prm": 46, "prm": 34, "prm-star": 41, "le-hg-prm": 22},
    "random": {"mira-prm": 48, "prm": 48, "prm-star": 48, "le-hg-prm": 48},
}
"""Validated seed-level successes (of 48) per family and algorithm (Table 3)."""

EXP9_SUCCESS_TOTAL: dict[str, int] = {"mira-prm": 96, "prm": 82, "prm-star": 89, "le-hg-prm": 70}
"""Validated seed-level successes of 144 per algorithm."""

EXP9_ROBUST: dict[str, int] = {"mira-prm": 30, "prm": 23, "prm-star": 27, "le-hg-prm": 19}
"""Units (of 48) with all 3 observed seeds validated."""

EXP9_MEAN_PAR2: dict[str, float] = {"mira-prm": 40.02, "prm": 51.68, "prm-star": 45.86,
                                    "le-hg-prm": 61.75}
"""Mean PAR-2 score, seconds."""

EXP9_CLEARANCE_MEDIAN_DIFF = 0.0
"""Median minimum-clearance difference (cells), the same for all three baselines."""


@dataclass(frozen=True)
class PaperEffect:
    """One Table 4 cell: the MIRA effect, its 95% CI and the Holm-adjusted p-value."""

    effect: float
    ci_low: float
    ci_high: float
    p_holm: float


ENDPOINT_SUCCESS = "seed-averaged success (pp)"
ENDPOINT_ROBUST = "observed robust k/k (pp)"
ENDPOINT_TIME = "common-success time (%)"
ENDPOINT_PAR2 = "PAR-2 (%)"
ENDPOINT_LENGTH = "path length (%)"
EXP9_ENDPOINTS = (ENDPOINT_SUCCESS, ENDPOINT_ROBUST, ENDPOINT_TIME, ENDPOINT_PAR2,
                  ENDPOINT_LENGTH)
"""Table 4 endpoints, in the paper's order (the robust label takes the observed k)."""

EXP9_TABLE4: dict[tuple[str, str], PaperEffect] = {
    (ENDPOINT_SUCCESS, "prm"): PaperEffect(9.72, 3.47, 15.28, 0.250),
    (ENDPOINT_SUCCESS, "prm-star"): PaperEffect(4.86, 1.39, 9.03, 0.250),
    (ENDPOINT_SUCCESS, "le-hg-prm"): PaperEffect(18.06, 12.50, 26.39, 0.1875),
    (ENDPOINT_ROBUST, "prm"): PaperEffect(14.58, 4.17, 22.92, 0.500),
    (ENDPOINT_ROBUST, "prm-star"): PaperEffect(6.25, 0.00, 12.50, 0.500),
    (ENDPOINT_ROBUST, "le-hg-prm"): PaperEffect(22.92, 16.67, 29.17, 0.375),
    (ENDPOINT_TIME, "prm"): PaperEffect(-52.23, -54.47, -45.66, 0.0234),
    (ENDPOINT_TIME, "prm-star"): PaperEffect(16.89, 6.87, 22.05, 0.0625),
    (ENDPOINT_TIME, "le-hg-prm"): PaperEffect(81.01, 79.86, 82.04, 0.0625),
    (ENDPOINT_PAR2, "prm"): PaperEffect(22.56, 9.07, 32.28, 0.125),
    (ENDPOINT_PAR2, "prm-star"): PaperEffect(12.73, 3.85, 22.21, 0.0117),
    (ENDPOINT_PAR2, "le-hg-prm"): PaperEffect(35.19, 27.35, 43.21, 0.0117),
    (ENDPOINT_LENGTH, "prm"): PaperEffect(-0.54, -1.25, -0.13, 0.125),
    (ENDPOINT_LENGTH, "prm-star"): PaperEffect(-1.77, -2.84, -1.07, 0.0938),
    (ENDPOINT_LENGTH, "le-hg-prm"): PaperEffect(-1.86, -2.70, -1.02, 0.125),
}
"""Table 4: (endpoint, baseline) -> effect [CI]; Holm p. Positive favours MIRA-PRM."""


# --------------------------------------------------------------------------------------- Exp.7


@dataclass(frozen=True)
class PaperS1Row:
    """One Table S1 row: success %, robust %, mean time (s), mean A*-reference ratio."""

    success_pct: float
    robust_pct: float
    time_s: float
    ratio: float
    ratio_units: int = 90
    """Units (of 90) with all seeds successful, over which the ratio is averaged."""


EXP7_UNITS = 90
"""Exp.7 units: 3 maps x 30 missions."""

EXP7_TABLE_S1: dict[str, PaperS1Row] = {
    "mira-prm": PaperS1Row(100.00, 100.00, 0.06533, 1.01527),
    "prm": PaperS1Row(99.86, 98.89, 0.03826, 1.04989),
    "prm-star": PaperS1Row(100.00, 100.00, 0.08999, 1.02591),
    "le-hg-prm": PaperS1Row(100.00, 100.00, 0.45061, 1.02722),
    "hg-prm": PaperS1Row(99.72, 97.78, 0.29175, 1.03670),
    "rrt": PaperS1Row(100.00, 100.00, 0.03776, 1.11373),
    "rrt-star": PaperS1Row(100.00, 100.00, 12.21445, 1.00147),
    "mmd-rrt": PaperS1Row(100.00, 100.00, 0.08849, 1.15354),
    "prm-rebuild": PaperS1Row(99.17, 93.33, 0.27860, 1.04768),
    "astar": PaperS1Row(100.00, 100.00, 0.05729, 1.00000),
    "iapf": PaperS1Row(35.56, 35.56, 8.28443, 1.02412, ratio_units=32),
}
"""Table S1 per algorithm (record names), in the paper's row order."""
