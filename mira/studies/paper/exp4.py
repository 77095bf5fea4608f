"""Exp.4 (target distribution) analysis.

Per mission pattern x algorithm: seed and robust success, mean time, complete-seed reference
ratio, nodes added and collision checks; MIRA-PRM against each baseline on the path ratio at
every pattern (Holm over all patterns and baselines); the paper's headline numbers.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from mira.analysis import stats as S
from mira.analysis.settings import Settings
from mira.analysis.tables import Table
from mira.studies.paper import development as D
from mira.studies.paper import published_dev as P

ENDPOINTS = (D.RATIO_EP,)
COLUMNS = ["pattern", "algorithm", "units", "runs", "success_pct", "robust_pct", "time_s",
           "ratio", "ratio_units", "nodes_added", "collision_checks"]


def analyze_exp4(records: pd.DataFrame, settings: Settings,
                 figures_dir: Path) -> tuple[list[Table], list[Path]]:
    """Exp.4 summary, pairwise path-ratio tests and the paper comparison (no figure)."""
    D.require(records, ("wall_time_s", "ref_ratio"))
    prep = D.prepare(records, settings, P.EXP4_CONDITIONS, P.EXP4_ALGORITHMS)
    notes = D.design_notes(prep, settings, P.EXP4_CONDITIONS, P.EXP4_ALGORITHMS)
    bases = [a for a in prep.algorithms if a != S.MIRA]
    pairs = D.pairwise(prep.units, ENDPOINTS, prep.conditions, bases, settings)
    summary = prep.summary.rename(columns={"condition": "pattern"})
    tables = [
        D.summary_table("exp4_patterns", "Target distribution: per pattern x algorithm",
                        summary, COLUMNS, [*notes, *D.MEASURE_NOTES]),
        D.pairwise_table("exp4_pairwise", "MIRA-PRM vs each baseline: path ratio per pattern",
                         pairs.rename(columns={"condition": "pattern"}), ENDPOINTS,
                         [prep.coverage.note(), *D.pairwise_notes(settings)]),
        D.paper_table("Exp.4", P.EXP4_HEADLINES, {"summary": prep.summary, "pairwise": pairs},
                      prep.coverage),
    ]
    return tables, []
