"""Exp.1 (scaling with the number of ordered targets) analysis.

Per target count x algorithm: seed and robust success, mean time, complete-seed reference ratio,
nodes added and collision checks (``development`` definitions); MIRA-PRM against each baseline
on time and ratio at every count (Wilcoxon, paired t, bootstrap CI; Holm per endpoint over all
counts and baselines); the time-vs-targets figure; the paper's headline numbers beside ours.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from mira.analysis import stats as S
from mira.analysis.settings import Settings
from mira.analysis.tables import Table
from mira.studies.paper import development as D
from mira.studies.paper import published_dev as P

ENDPOINTS = (D.TIME_EP, D.RATIO_EP)
COLUMNS = ["condition", "targets", "algorithm", "units", "runs", "success_pct", "robust_pct",
           "time_s", "ratio", "ratio_units", "nodes_added", "collision_checks"]


def with_targets(summary: pd.DataFrame) -> pd.DataFrame:
    """The summary with the target count of each condition (``targets-4`` -> 4)."""
    return summary.assign(targets=summary["condition"].map(D.level_number))


def time_figure(summary: pd.DataFrame, algorithms: list[str], out: Path) -> Path:
    """Mean planning time against the target count, one line per algorithm."""
    panel = D.LinePanel("Mean planning time (validated seeds)", "ordered targets",
                        "mean time (s, log scale)",
                        D.series_by_algorithm(summary, "targets", "time_s", algorithms),
                        logy=True)
    return D.line_figure([panel], out / "time_vs_targets.png",
                         "Exp.1 scaling with the number of ordered targets")


def analyze_exp1(records: pd.DataFrame, settings: Settings,
                 figures_dir: Path) -> tuple[list[Table], list[Path]]:
    """Exp.1 summary, pairwise tests, paper comparison and the time-vs-targets figure."""
    D.require(records, ("wall_time_s", "ref_ratio"))
    prep = D.prepare(records, settings, P.EXP1_CONDITIONS, P.EXP1_ALGORITHMS)
    summary = with_targets(prep.summary)
    notes = D.design_notes(prep, settings, P.EXP1_CONDITIONS, P.EXP1_ALGORITHMS)
    bases = [a for a in prep.algorithms if a != S.MIRA]
    pairs = D.pairwise(prep.units, ENDPOINTS, prep.conditions, bases, settings)
    tables = [
        D.summary_table("exp1_scaling", "Scaling with target count: per count x algorithm",
                        summary, COLUMNS, [*notes, *D.MEASURE_NOTES]),
        D.pairwise_table("exp1_pairwise", "MIRA-PRM vs each baseline: time and ratio", pairs,
                         ENDPOINTS, [prep.coverage.note(), *D.pairwise_notes(settings)]),
        D.paper_table("Exp.1", P.EXP1_HEADLINES, {"summary": summary, "pairwise": pairs},
                      prep.coverage),
    ]
    return tables, [time_figure(summary, prep.algorithms, figures_dir)]
