"""Exp.6 (ablation: cumulative and leave-one-out) analysis.

The 10 labelled configuration rows (``paper_dev.EXP6_ROWS``): per row seed and robust success,
mean time, complete-seed reference ratio, nodes added and collision checks. "+mission flow"
(mission-static) and "-feedback" (loo-feedback) are the same configuration, and the full model
runs twice (cumulative and as the LOO reference): all 10 rows are shown, deduplication is left
to the reader. Each LOO row is tested against the LOO reference (Wilcoxon, paired t, bootstrap
CI; Holm per endpoint across the LOO rows).
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from mira.analysis import stats as S
from mira.analysis.settings import Settings
from mira.analysis.tables import Table
from mira.studies.paper import development as D
from mira.studies.paper import published_dev as P

ENDPOINTS = (D.SUCCESS_EP, D.TIME_EP, D.RATIO_EP, D.NODES_EP, D.CHECKS_EP)
COLUMNS = ["row", "block", "configuration", "algorithm", "units", "runs", "success_pct",
           "robust_pct", "time_s", "ratio", "ratio_units", "nodes_added", "collision_checks"]


def labelled_rows(summary: pd.DataFrame) -> pd.DataFrame:
    """The summary in the 10-row order with row numbers and labels; other rows after."""
    parts = []
    for i, (cond, alg, name) in enumerate(P.EXP6_ROWS, start=1):
        hit = summary[(summary["condition"] == cond) & (summary[S.METHOD] == alg)]
        parts.append(hit.assign(row=i, block=cond, configuration=name))
    known = {(c, a) for c, a, _ in P.EXP6_ROWS}
    rest = summary[[(c, a) not in known for c, a in zip(summary["condition"],
                                                        summary[S.METHOD], strict=True)]]
    parts.append(rest.assign(row=pd.NA, block=rest["condition"], configuration=rest[S.METHOD]))
    return pd.concat(parts, ignore_index=True)


def absent_rows(summary: pd.DataFrame) -> list[str]:
    """A note naming the labelled rows the records lack."""
    have = set(zip(summary["condition"], summary[S.METHOD], strict=True))
    missing = [f"{c}: {name}" for c, a, name in P.EXP6_ROWS if (c, a) not in have]
    return ["rows absent from these records: " + ", ".join(missing)] if missing else []


def analyze_exp6(records: pd.DataFrame, settings: Settings,
                 figures_dir: Path) -> tuple[list[Table], list[Path]]:
    """Exp.6 ten-row table, LOO tests against the reference and the paper comparison."""
    D.require(records, ("wall_time_s", "ref_ratio"))
    algs = list(dict.fromkeys(a for _, a, _ in P.EXP6_ROWS))
    prep = D.prepare(records, settings, P.EXP6_CONDITIONS, algs)
    rows = labelled_rows(prep.summary)
    notes = [prep.coverage.note(), D.seeds_note(prep.units, settings),
             *D.absent_note(prep.conditions, P.EXP6_CONDITIONS, "conditions"),
             *absent_rows(prep.summary),
             "+mission flow (mission-static) and -feedback (loo-feedback) are the same "
             "configuration; the full model appears twice (cumulative, LOO reference)",
             *D.MEASURE_NOTES]
    loo = [a for c, a, _ in P.EXP6_ROWS if c == P.LOO and a != S.MIRA]
    pairs = D.pairwise(prep.units, ENDPOINTS, [P.LOO], loo, settings)
    tables = [
        D.summary_table("exp6_ablation", "Ablation: the 10 labelled configuration rows", rows,
                        COLUMNS, notes),
        D.pairwise_table("exp6_loo_tests", "Leave-one-out rows vs the LOO reference (full "
                         "MIRA-PRM)", pairs, ENDPOINTS,
                         [prep.coverage.note(), *D.pairwise_notes(settings, "the reference")]),
        D.paper_table("Exp.6", P.EXP6_HEADLINES, {"summary": prep.summary, "pairwise": pairs},
                      prep.coverage),
    ]
    return tables, []
