"""The per-algorithm comparison (`analysis: compare`, and Exp.7's Table S1): success, robust
success, time and A*-reference ratio per algorithm, their map-cluster CIs, time vs ratio.

Definitions: spec experiments.md sections 2-3 and 5 ("Development"). Per algorithm over the
units (map-mission pairs): seed-level success over units x seeds (a missing seed counts as a
failure), robust success (all seeds validated), mean planning time (per-unit mean over the
validated seeds, then the mean over units with one) and mean A*-reference ratio over the units
whose seeds all validated, with the number of such units (the paper's "32/90" for IAPF).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd

from mira.analysis import figures
from mira.analysis import inference as I
from mira.analysis import stats as S
from mira.analysis.labels import TABLE_ORDER, paper_label
from mira.analysis.settings import Settings, check_columns, ordered
from mira.analysis.tables import Coverage, Table
from mira.records import schema as R

REQUIRED = R.columns("family", "map_id", "mission_id", "algorithm", "seed", "validated",
                     "wall_time_s", "ref_ratio")

FAMILIES = ("regular", "cross-zone", "bottleneck")
"""Exp.7 map families, in the paper's order."""

COLUMNS = ["algorithm", "runs", "success_pct", "robust_pct", "time_s", "ratio", "ratio_units",
           "units"]


def algorithm_order(frame: pd.DataFrame) -> list[str]:
    """Algorithms of the frame in Table S1 order (unknown ones last, sorted)."""
    return ordered(frame["algorithm"], TABLE_ORDER)


def per_unit(frame: pd.DataFrame, settings: Settings) -> pd.DataFrame:
    """Per unit and algorithm: seeds, successes, robust, mean time and complete-seed ratio."""
    robust = S.robust_success(frame, protocol_k=settings.protocol_k)
    time = S.unit_mean(frame, "wall_time_s", validated_only=True)
    ratio = S.unit_mean(frame, "ref_ratio", validated_only=True)
    keys = [c for c in time.columns if c not in ("wall_time_s", "n_finite", "n_seeds")]
    out = robust.table.merge(time[[*keys, "wall_time_s"]], on=keys)
    out = out.merge(ratio[[*keys, "ref_ratio", "n_finite"]], on=keys)
    out.loc[out["n_finite"] < robust.k, "ref_ratio"] = np.nan
    out["k"] = robust.k
    return out


def summary(units: pd.DataFrame) -> pd.DataFrame:
    """Table S1 numbers per algorithm from the per-unit frame."""
    rows = []
    for alg, g in units.groupby("algorithm", sort=False):
        ratio = g["ref_ratio"].dropna()
        rows.append({"algorithm": alg, "runs": int(g["n_seeds"].sum()),
                     "success_pct": 100 * g["n_success"].sum() / (len(g) * int(g["k"].iloc[0])),
                     "robust_pct": 100 * g["robust"].mean(),
                     "time_s": g["wall_time_s"].mean(),
                     "ratio": ratio.mean() if len(ratio) else np.nan,
                     "ratio_units": len(ratio), "units": len(g)})
    return pd.DataFrame(rows, columns=COLUMNS)


def _in_order(frame: pd.DataFrame, order: list[str]) -> pd.DataFrame:
    """Rows sorted by ``order`` of the algorithm column."""
    rank = {a: i for i, a in enumerate(order)}
    return frame.sort_values("algorithm", key=lambda s: s.map(rank), kind="stable")


def table_s1(frame: pd.DataFrame, units: pd.DataFrame, coverage: Coverage) -> Table:
    """Per algorithm: success %, robust %, mean time (validated), mean ratio with its units."""
    summ = _in_order(summary(units), algorithm_order(frame)).reset_index(drop=True)
    k = int(units["k"].iloc[0])
    notes = [coverage.note(),
             f"success: validated runs of units x {k} seeds; robust: all {k} seeds validated",
             "time_s: per-unit mean wall time of the validated seeds, averaged over units "
             "with at least one",
             "ratio: mean A*-reference ratio over the units whose seeds all validated "
             "(ratio_units of units)"]
    notes += [f"{paper_label(r.algorithm)}: path-quality summary available for "
              f"{r.ratio_units}/{r.units} units"
              for r in summ.itertuples() if r.ratio_units < r.units]
    summ["algorithm"] = summ["algorithm"].map(paper_label)
    formats = {"success_pct": ".2f", "robust_pct": ".2f", "time_s": ".5f", "ratio": ".5f"}
    return Table("tableS1_cross_family", "Cross-family comparison under configured settings",
                 summ, tuple(notes), formats)


def family_points(frame: pd.DataFrame, units: pd.DataFrame) -> pd.DataFrame:
    """Per family and algorithm: mean time and mean ratio (the figure's points)."""
    parts = []
    for fam in ordered(units["family"].astype(str), FAMILIES):
        summ = summary(units[units["family"] == fam]).assign(family=fam)
        parts.append(_in_order(summ, algorithm_order(frame)))
    points = pd.concat(parts, ignore_index=True)
    points["algorithm"] = points["algorithm"].map(paper_label)
    return points[["family", "algorithm", "time_s", "ratio"]]


def _ci(values: pd.Series, maps: pd.Series, families: pd.Series,
        settings: Settings) -> tuple[float, float, float]:
    """Estimate and map-cluster bootstrap 95% CI of the mean of `values` (finite only)."""
    keep = np.isfinite(values.to_numpy(dtype=float))
    if not keep.any():
        return np.nan, np.nan, np.nan
    ci = I.cluster_bootstrap(values.to_numpy(dtype=float)[keep], maps.to_numpy()[keep],
                             families.to_numpy()[keep], n_resamples=settings.resamples,
                             rng=settings.seed)
    return ci.estimate, ci.low, ci.high


def ci_table(frame: pd.DataFrame, units: pd.DataFrame, settings: Settings,
             coverage: Coverage) -> Table:
    """Per algorithm: success %, time and ratio with topology-stratified map-cluster
    bootstrap 95% CIs (units resampled with their maps, within each family)."""
    family = frame.drop_duplicates("map_id").set_index("map_id")["family"]
    rows = []
    for alg, g in _in_order(units, algorithm_order(frame)).groupby("algorithm", sort=False):
        fams = g["map_id"].map(family)
        row = {"algorithm": paper_label(alg), "units": len(g), "maps": g["map_id"].nunique()}
        for name, values in (("success_pct", 100 * g["n_success"] / g["k"]),
                             ("time_s", g["wall_time_s"]), ("ratio", g["ref_ratio"])):
            est, low, high = _ci(values, g["map_id"], fams, settings)
            row.update({name: est, f"{name}_low": low, f"{name}_high": high})
        rows.append(row)
    notes = (coverage.note(),
             f"95% CIs: topology-stratified map-cluster bootstrap, {settings.resamples} "
             "resamples (units move with their maps)",
             "success_pct: mean per-unit seed success; time_s: over units with a validated "
             "seed; ratio: over units whose seeds all validated")
    formats = {c: ".2f" for c in ("success_pct", "success_pct_low", "success_pct_high")}
    formats.update({c: ".5f" for c in ("time_s", "time_s_low", "time_s_high", "ratio",
                                       "ratio_low", "ratio_high")})
    return Table("compare_cis", "Per-algorithm success, time and ratio with map-cluster CIs",
                 pd.DataFrame(rows), notes, formats)


SecondTable = Callable[[pd.DataFrame, pd.DataFrame, Settings, Coverage], Table]
"""The table after Table S1: the map-cluster CIs (`ci_table`), or a study's own (the paper's)."""


def analyze_table_s1(records: pd.DataFrame, settings: Settings, figures_dir: Path,
                     second: SecondTable, title: str) -> tuple[list[Table], list[Path]]:
    """Table S1, the `second` table, and the time-vs-ratio figure titled `title`."""
    check_columns(records, REQUIRED)
    units = per_unit(records, settings)
    cover = settings.counter.coverage(records)
    tables = [table_s1(records, units, cover), second(records, units, settings, cover)]
    path = figures_dir / "time_vs_ratio.png"
    figures.time_vs_ratio(family_points(records, units), path, title)
    return tables, [path]


def analyze_compare(records: pd.DataFrame, settings: Settings,
                    figures_dir: Path) -> tuple[list[Table], list[Path]]:
    """Table S1's per-algorithm comparison for any set of planners (e.g. plug-ins) on any
    maps, without the paper's numbers: `analysis: compare` in a definition."""
    return analyze_table_s1(records, settings, figures_dir, ci_table,
                            "Mean planning time vs A*-reference ratio, per map family")
