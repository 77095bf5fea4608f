"""Exp.7 (cross-family comparison) analysis: Table S1 (`mira.analysis.compare`), the paper
comparison, time vs ratio."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from mira.analysis.compare import analyze_table_s1, summary
from mira.analysis.settings import Settings
from mira.analysis.tables import Coverage, Table
from mira.studies.paper import published as paper


def paper_table(units: pd.DataFrame, coverage: Coverage) -> Table:
    """Table S1 of the paper beside ours (difference = ours - paper)."""
    ours = summary(units).set_index("algorithm")
    rows = []
    for alg, ref in paper.EXP7_TABLE_S1.items():
        got = ours.loc[alg] if alg in ours.index else pd.Series(dtype=float)
        for item, col, value in (("success %", "success_pct", ref.success_pct),
                                 ("robust %", "robust_pct", ref.robust_pct),
                                 ("time s", "time_s", ref.time_s), ("ratio", "ratio", ref.ratio),
                                 ("ratio units", "ratio_units", ref.ratio_units)):
            mine = float(got.get(col, np.nan))
            rows.append({"item": item, "algorithm": paper.label(alg), "paper": float(value),
                         "ours": mine, "difference": mine - float(value)})
    notes = (coverage.note(), "paper: spec experiments.md section 3 (the paper's Table S1, "
                              f"{paper.EXP7_UNITS} units); difference = ours - paper")
    return Table("paper_vs_ours", "Exp.7 Table S1: paper vs this rerun", pd.DataFrame(rows),
                 notes, {"paper": ".5g", "ours": ".5g", "difference": ".4g"})


def _paper_table(records: pd.DataFrame, units: pd.DataFrame, settings: Settings,
                 coverage: Coverage) -> Table:
    return paper_table(units, coverage)


def analyze_exp7(records: pd.DataFrame, settings: Settings,
                 figures_dir: Path) -> tuple[list[Table], list[Path]]:
    """Table S1, its paper comparison, and the time-vs-ratio figure."""
    return analyze_table_s1(records, settings, figures_dir, _paper_table,
                            "Exp.7 mean planning time vs A*-reference ratio, per map family")
