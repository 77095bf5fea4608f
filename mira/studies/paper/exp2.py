"""Exp.2 (repeated queries on one persistent roadmap) analysis.

Each record is one mission-seed with its 48 queries as per-leg lists. The queries are collapsed
per mission-seed first [DC]: success = every query succeeded and the run validated; online time
= the run's total wall time over all queries (``query_time_s``, the sum of the per-leg times,
is shown beside it); ratio = the mean over the legs with a successful length and a finite
reference of leg length / reference length. Units and tests then follow ``development``
(ratio: missions whose seeds all succeeded). Nodes added by query index = the mean over
mission-seeds of ``leg_nodes_added[i]`` (legs never planned are left out).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from mira.analysis.settings import Settings
from mira.analysis.tables import Table
from mira.studies.paper import development as D
from mira.studies.paper import published_dev as P

QUERY_TIME = D.Measure("query_time_s", "query_time_s", validated_only=True)
MEASURES = (D.TIME, QUERY_TIME, D.RATIO, D.NODES, D.CHECKS)
ENDPOINTS = (D.SUCCESS_EP, D.TIME_EP, D.RATIO_EP)
BASELINES = ("feedback-only", "mission-only", "prm")
COLUMNS = ["condition", "algorithm", "units", "runs", "successes", "success_pct", "robust_pct",
           "time_s", "query_time_s", "ratio", "ratio_units", "nodes_added", "collision_checks"]


def leg_array(value: Any) -> np.ndarray:
    """A per-leg list as floats (None -> NaN; a missing list -> empty)."""
    if value is None or (np.isscalar(value) and pd.isna(value)):
        return np.zeros(0)
    return np.array([np.nan if v is None else float(v) for v in value], dtype=float)


def leg_ratio(lengths: np.ndarray, references: np.ndarray) -> float:
    """Mean of length / reference over the legs with both finite (NaN when none)."""
    n = min(len(lengths), len(references))
    with np.errstate(invalid="ignore", divide="ignore"):
        r = lengths[:n] / references[:n]
    r = r[np.isfinite(r)]
    return float(r.mean()) if len(r) else float("nan")


def all_queries_ok(record: pd.Series) -> bool:
    """True when the run validated and every query leg succeeded."""
    legs = record.get("leg_success")
    if legs is None or (np.isscalar(legs) and pd.isna(legs)):
        return bool(record["validated"])
    return bool(record["validated"]) and len(legs) > 0 and bool(np.all(np.asarray(legs, bool)))


def collapse(records: pd.DataFrame) -> pd.DataFrame:
    """One row per mission-seed: success, online time, query time and the mean leg ratio."""
    rows = records.apply(lambda r: pd.Series({
        "validated": all_queries_ok(r),
        "query_time_s": np.nansum(leg_array(r.get("leg_time_s"))),
        "ref_ratio": leg_ratio(leg_array(r.get("leg_length")),
                               leg_array(r.get("leg_reference_length")))}), axis=1)
    base = records.drop(columns=[c for c in rows.columns if c in records.columns])
    return pd.concat([base, rows], axis=1)


def nodes_by_query(records: pd.DataFrame, algorithms: list[str]) -> pd.DataFrame:
    """Long frame: algorithm, query (1-based), mean nodes added over mission-seeds, n."""
    rows = []
    for alg in algorithms:
        legs = [leg_array(v) for v in records.loc[records["algorithm"] == alg,
                                                  "leg_nodes_added"]]
        width = max((len(v) for v in legs), default=0)
        mat = np.full((len(legs), width), np.nan)
        for i, v in enumerate(legs):
            mat[i, :len(v)] = v
        for q in range(width):
            col = mat[:, q][np.isfinite(mat[:, q])]
            rows.append({"algorithm": alg, "query": q + 1, "n": len(col),
                         "nodes_added": float(col.mean()) if len(col) else np.nan})
    return pd.DataFrame(rows, columns=["algorithm", "query", "n", "nodes_added"])


def nodes_table(long: pd.DataFrame, epochs: int | None, notes: list[str]) -> Table:
    """Nodes added by query index: one column per algorithm."""
    wide = long.pivot(index="query", columns="algorithm", values="nodes_added")
    wide = wide[list(dict.fromkeys(long["algorithm"]))]
    wide.columns = [P.label(a) for a in wide.columns]
    wide = wide.reset_index()
    if epochs and len(wide) % epochs == 0:
        per = len(wide) // epochs
        wide.insert(1, "epoch", (wide["query"] - 1) // per + 1)
    fmt = {c: ".2f" for c in wide.columns}
    return Table("exp2_nodes_added_by_query", "Mean nodes added by query index", wide,
                 tuple(notes), fmt)


def nodes_figure(long: pd.DataFrame, algorithms: list[str], out: Path) -> Path:
    """Mean nodes added against the query index, one line per algorithm."""
    panel = D.LinePanel("Mean nodes added per query", "query index", "mean nodes added",
                        D.series_by_algorithm(long, "query", "nodes_added", algorithms))
    return D.line_figure([panel], out / "nodes_added_by_query.png",
                         "Exp.2 repeated queries on one persistent roadmap")


def epochs_of(records: pd.DataFrame) -> int | None:
    """The patrol's epoch count when the records agree on one."""
    if "epochs" not in records.columns:
        return None
    values = set(pd.to_numeric(records["epochs"], errors="coerce").dropna().astype(int))
    return values.pop() if len(values) == 1 else None


def analyze_exp2(records: pd.DataFrame, settings: Settings,
                 figures_dir: Path) -> tuple[list[Table], list[Path]]:
    """Exp.2 per-algorithm summary, pairwise tests, nodes by query, paper comparison, figure."""
    D.require(records, ("wall_time_s", "leg_success", "leg_length", "leg_reference_length",
                        "leg_nodes_added"))
    cover = settings.counter.coverage(records)
    prep = D.prepare(collapse(records), settings, P.EXP2_CONDITIONS, P.EXP2_ALGORITHMS,
                     MEASURES, cover)
    notes = D.design_notes(prep, settings, P.EXP2_CONDITIONS, P.EXP2_ALGORITHMS)
    pairs = D.pairwise(prep.units, ENDPOINTS, prep.conditions, BASELINES, settings)
    long = nodes_by_query(records, prep.algorithms)
    tables = [
        D.summary_table("exp2_repeated_queries", "Repeated queries: per algorithm, queries "
                        "collapsed per mission-seed", prep.summary, COLUMNS,
                        [*notes, "success: all queries of a mission-seed succeeded; time_s: "
                         "total online wall time of the mission-seed; query_time_s: sum of "
                         "its per-query times; ratio: mean leg ratio over legs with a "
                         "reference", *D.MEASURE_NOTES[:1], *D.MEASURE_NOTES[2:]],
                        {"query_time_s": ".5f"}),
        D.pairwise_table("exp2_pairwise", "MIRA-PRM vs Feedback-only, Mission-only and PRM",
                         pairs, ENDPOINTS, [cover.note(), *D.pairwise_notes(settings)]),
        nodes_table(long, epochs_of(records),
                    [cover.note(), "mean over mission-seeds of leg_nodes_added[query - 1]; "
                     "legs never planned are left out"]),
        D.paper_table("Exp.2", P.EXP2_HEADLINES, {"summary": prep.summary, "pairwise": pairs,
                                                  "nodes_by_query": long}, cover),
    ]
    return tables, [nodes_figure(long, prep.algorithms, figures_dir)]
