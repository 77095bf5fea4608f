"""The Exp.9 protocol on public maps at several ceilings (`experiments/movingai.yaml`).

Per ceiling condition: seed-level and robust (all seeds validated) success by family and
algorithm; Table-4-style effects of each MIRA-PRM profile against each baseline, with the same
estimators as Exp.9 (map-cluster bootstrap stratified by family, map-level sign-flip, Holm
within each endpoint across the baselines of one profile and ceiling); a success-versus-ceiling
figure with one panel per family. A condition without a node ceiling holds the ceiling-exempt
reference (A*), reported beside the roadmaps but not contrasted.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from mira.analysis import stats as S
from mira.analysis import verdict as V
from mira.analysis.tables import Table
from mira.errors import InputError
from mira.records import schema as R
from mira.studies.paper import development as D
from mira.studies.paper import exp9 as E
from mira.studies.paper import published_dev as paper_dev

REQUIRED = (*E.REQUIRED, *R.columns("node_ceiling"))
BASELINES = ("prm", "prm-star", "le-hg-prm")
"""The roadmap baselines each MIRA-PRM profile is contrasted with."""


def mira_methods(frame: pd.DataFrame) -> list[str]:
    """The MIRA-PRM methods present: the default first, then its other profiles."""
    names = sorted(set(frame[S.METHOD]))
    return [n for n in names if n == S.MIRA] + [n for n in names if n.startswith(S.MIRA + ":")]


def ceilings(records: pd.DataFrame) -> dict[str, int | None]:
    """Condition -> its node ceiling (None for ceiling-exempt conditions), by ceiling."""
    out: dict[str, int | None] = {}
    for cond, sub in records.groupby("condition", sort=False):
        values = sub["node_ceiling"].dropna()
        out[str(cond)] = int(values.max()) if len(values) else None
    return dict(sorted(out.items(), key=lambda kv: (kv[1] is None, kv[1] or 0, kv[0])))


def success_frame(records: pd.DataFrame, conds: dict[str, int | None]) -> pd.DataFrame:
    """Per condition x family x algorithm (and an all-maps row): runs, successes, robust units."""
    rows = []
    for cond, ceiling in conds.items():
        sub = records[records["condition"] == cond]
        robust = S.robust_success(sub)
        counts = E.success_counts(robust)
        total = counts.groupby("algorithm", as_index=False).sum(numeric_only=True)
        total["family"] = "all"
        for part in (counts, total):
            rows.append(part.assign(condition=cond, ceiling=ceiling, seeds=robust.k))
    out = pd.concat(rows, ignore_index=True)
    out["success_pct"] = 100 * out["successes"] / out["runs"]
    out["robust_pct"] = 100 * out["robust"] / out["units"]
    algs = E.ordered(out["algorithm"], [*mira_methods(out), *BASELINES, "astar"])
    fams = E.ordered(out["family"], ["all"])
    out = D.sort_by(out, {"condition": list(conds), "family": fams, "algorithm": algs})
    return out[["condition", "ceiling", "family", "algorithm", "units", "seeds", "runs",
                "successes", "success_pct", "robust", "robust_pct"]]


def effects(records: pd.DataFrame, conds: dict[str, int | None],
            settings: E.Settings) -> pd.DataFrame:
    """Table-4 endpoints of every MIRA-PRM profile against each baseline, per ceiling."""
    blocks = []
    for cond, ceiling in conds.items():
        if ceiling is None:
            continue
        sub = records[records["condition"] == cond]
        bases = [b for b in BASELINES if b in set(sub[S.METHOD])]
        for mira in mira_methods(sub):
            frame = sub[sub[S.METHOD].isin([mira, *bases])]
            frame = frame.assign(**{S.METHOD: frame[S.METHOD].replace(mira, S.MIRA)})
            if not bases:
                continue
            robust = S.robust_success(frame, protocol_k=settings.protocol_k)
            eps = E.endpoints(frame, robust)
            block = E.effects_frame(eps, settings, E.roster_of(frame), paper_dev.label(mira))
            blocks.append(block.assign(ceiling=ceiling, mira=paper_dev.label(mira)))
    if not blocks:
        raise InputError("no ceiling condition holds MIRA-PRM and a baseline to contrast")
    out = pd.concat(blocks, ignore_index=True)
    return out[["ceiling", "mira", "endpoint", "baseline", "effect", "ci_low", "ci_high",
                "p_raw", "p_holm", "n_units", "n_maps", "interpretation"]]


def success_figure(success: pd.DataFrame, out: Path) -> Path:
    """Seed-level success against the ceiling, one panel per family (A* as a flat line)."""
    bound = success[success["ceiling"].notna()]
    ref = success[success["ceiling"].isna()]
    xs = np.sort(bound["ceiling"].unique().astype(float))
    panels = []
    fams = E.ordered(success["family"], ["all"])
    for fam in fams:
        part = bound[bound["family"] == fam]
        algs = E.ordered(part["algorithm"], [*mira_methods(part), *BASELINES])
        series = D.series_by_algorithm(part, "ceiling", "success_pct", algs)
        for alg, sub in ref[ref["family"] == fam].groupby("algorithm"):
            series.append((paper_dev.label(str(alg)) + " (no ceiling)", xs,
                           np.full(len(xs), float(sub["success_pct"].iloc[0]))))
        panels.append(D.LinePanel(str(fam), "resident-node ceiling", "seed-level success (%)",
                                  series, logx=True))
    return D.line_figure(panels, out / "success_vs_ceiling.png",
                         "Validated success against the resident-node ceiling, per family",
                         columns=3)


def analyze_movingai(records: pd.DataFrame, settings: E.Settings,
                     figures_dir: Path) -> tuple[list[Table], list[Path]]:
    """Success by family and ceiling, robust success, effects per ceiling, and the figure."""
    E.check_columns(records, REQUIRED)
    if not mira_methods(records):
        raise InputError(f"no {S.MIRA} records to analyse")
    conds = ceilings(records)
    cover = settings.counter.coverage(records)
    success = success_frame(records, conds)
    eff = effects(records, conds, settings)
    seeds = sorted(set(success["seeds"]))
    k = seeds[-1] if seeds else 0
    tables = [
        Table("movingai_success", "Validated success by family and ceiling", success,
              (cover.note(),
               "success: validated runs of units x seeds (a missing seed counts as a failure); "
               f"robust: units with all {k} seeds validated",
               "ceiling empty: a ceiling-exempt reference condition"),
              {"success_pct": ".1f", "robust_pct": ".1f"}),
        Table("movingai_effects", "Each MIRA-PRM profile against each baseline, per ceiling",
              eff,
              (cover.note(),
               "estimators as Exp.9 Table 4: success in pp (MIRA - baseline); time, PAR-2 and "
               "path length as 100 (mean_b - mean_MIRA) / mean_b; positive favours MIRA-PRM",
               f"95% CI: family-stratified map-cluster bootstrap, {settings.resamples} "
               f"resamples, seed {settings.seed}; p_raw: map-level sign-flip; p_holm: Holm "
               "within each endpoint across the baselines of one profile and ceiling",
               V.rule_note("p_holm", V.SIGN_FLIP)),
              {"effect": ".2f", "ci_low": ".2f", "ci_high": ".2f", "p_raw": ".4f",
               "p_holm": ".4f"}),
    ]
    return tables, [success_figure(success, figures_dir)]
