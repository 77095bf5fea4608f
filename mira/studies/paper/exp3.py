"""Exp.3 (resident-node budget) analysis.

Per ceiling x algorithm: seed and robust success, complete-seed reference ratio, mean time,
nodes added and collision checks; MIRA-PRM against each baseline on success, ratio and time
at every ceiling (Holm per endpoint over all ceilings and baselines); the MIRA - PRM and
MIRA - PRM* success differences per ceiling; success and ratio against the ceiling; the paper's
headline numbers. HG-PRM and LE-HG-PRM are ceiling-exempt: their records carry the ceiling
label only (``node_ceiling`` null), so they are grouped by the condition label.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from mira.analysis import stats as S
from mira.analysis.settings import Settings
from mira.analysis.tables import Table
from mira.studies.paper import development as D
from mira.studies.paper import published_dev as P

RATIO_ANY = D.Measure("ratio_any_seed", "ref_ratio", validated_only=True)
"""The ratio over the validated seeds of every mission (not only complete-seed missions)."""
MEASURES = (*D.STANDARD_MEASURES, RATIO_ANY)
ENDPOINTS = (D.SUCCESS_EP, D.RATIO_EP, D.TIME_EP)
SUCCESS_BASELINES = ("prm", "prm-star")
COLUMNS = ["condition", "ceiling", "algorithm", "units", "runs", "successes", "success_pct",
           "robust_pct", "ratio", "ratio_units", "ratio_any_seed", "time_s", "nodes_added",
           "collision_checks"]
RATIO_ANY_NOTE = ("ratio_any_seed: per-mission mean ratio of the validated seeds, averaged over "
                  "every mission with one (sensitivity: low budgets leave few complete-seed "
                  "missions)")
DIFF_COLUMNS = ["condition", "baseline", "n", "mira_mean", "baseline_mean", "diff", "ci_low",
                "ci_high", "p_wilcoxon", "p_wilcoxon_holm", "p_t_holm", "interpretation"]


def with_ceiling(summary: pd.DataFrame) -> pd.DataFrame:
    """The summary with the ceiling of each condition (``ceiling-40`` -> 40)."""
    return summary.assign(ceiling=summary["condition"].map(D.level_number))


def success_difference(pairs: pd.DataFrame, notes: list[str]) -> Table:
    """MIRA - PRM and MIRA - PRM* seed-success differences (pp) at each ceiling."""
    sub = pairs[(pairs["endpoint"] == D.SUCCESS_EP.key)
                & pairs["baseline"].isin(SUCCESS_BASELINES)][DIFF_COLUMNS]
    sub = sub.rename(columns={"mira_mean": "mira_success_pct",
                              "baseline_mean": "baseline_success_pct", "diff": "diff_pp"})
    sub = sub.assign(baseline=sub["baseline"].map(P.label)).reset_index(drop=True)
    formats = {"mira_success_pct": ".2f", "baseline_success_pct": ".2f", "diff_pp": ".2f",
               "ci_low": ".2f", "ci_high": ".2f", "p_wilcoxon": ".3g",
               "p_wilcoxon_holm": ".3g", "p_t_holm": ".3g"}
    return Table("exp3_success_difference", "MIRA-PRM - PRM and MIRA-PRM - PRM* seed success "
                 "per ceiling", sub, tuple(notes), formats)


def ceiling_figure(summary: pd.DataFrame, algorithms: list[str], out: Path) -> Path:
    """Seed success and complete-seed ratio against the ceiling, one line per algorithm."""
    panels = [D.LinePanel("Seed-level success", "resident-node ceiling N_max (log scale)",
                          "success (%)",
                          D.series_by_algorithm(summary, "ceiling", "success_pct", algorithms),
                          logx=True),
              D.LinePanel("A*-reference ratio (complete-seed missions)",
                          "resident-node ceiling N_max (log scale)", "mean ratio",
                          D.series_by_algorithm(summary, "ceiling", "ratio", algorithms),
                          logx=True)]
    return D.line_figure(panels, out / "success_and_ratio_vs_ceiling.png",
                         "Exp.3 resident-node budget")


def analyze_exp3(records: pd.DataFrame, settings: Settings,
                 figures_dir: Path) -> tuple[list[Table], list[Path]]:
    """Exp.3 summary, pairwise tests, success differences, paper comparison and figure."""
    D.require(records, ("wall_time_s", "ref_ratio"))
    prep = D.prepare(records, settings, P.EXP3_CONDITIONS, P.EXP3_ALGORITHMS, MEASURES)
    summary = with_ceiling(prep.summary)
    notes = D.design_notes(prep, settings, P.EXP3_CONDITIONS, P.EXP3_ALGORITHMS)
    exempt = [P.label(a) for a in P.EXP3_CEILING_EXEMPT if a in prep.algorithms]
    if exempt:
        notes.append("ceiling-exempt (grouped by the condition label): " + ", ".join(exempt))
    bases = [a for a in prep.algorithms if a != S.MIRA]
    pairs = D.pairwise(prep.units, ENDPOINTS, prep.conditions, bases, settings)
    pair_notes = [prep.coverage.note(), *D.pairwise_notes(settings)]
    tables = [
        D.summary_table("exp3_budget", "Resident-node budget: per ceiling x algorithm", summary,
                        COLUMNS, [*notes, *D.MEASURE_NOTES, RATIO_ANY_NOTE],
                        {"ratio_any_seed": ".5f"}),
        D.pairwise_table("exp3_pairwise", "MIRA-PRM vs each baseline: success, ratio, time",
                         pairs, ENDPOINTS, pair_notes),
        success_difference(pairs, [*pair_notes, "rows: the PRM and PRM* contrasts of "
                                                "exp3_pairwise (Holm over all its success "
                                                "contrasts)"]),
        D.paper_table("Exp.3", P.EXP3_HEADLINES, {"summary": summary, "pairwise": pairs},
                      prep.coverage),
    ]
    return tables, [ceiling_figure(summary, prep.algorithms, figures_dir)]
