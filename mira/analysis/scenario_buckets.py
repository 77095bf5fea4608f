"""Scenario campaigns (missions from Moving AI `.scen` files, `analysis: scenarios`).

Per planner and bucket (a length class of the file: bucket b holds optima in [4b, 4b + 4)):
validated success, suboptimality = delivered length / published optimum over the validated runs
(mean, median, max), the same for the planner's path before its shortcut (`raw_path_length`),
and time; then the planners side by side. The optimum is an 8-connected grid length, so an
any-angle path can be shorter (a ratio below 1); A*'s own grid path (raw) must equal it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from mira.analysis.labels import label
from mira.analysis.settings import Settings, check_columns, ordered
from mira.analysis.tables import Table
from mira.errors import InputError
from mira.records import schema as R

REQUIRED = R.columns("algorithm", "map_id", "mission_id", "seed", "validated", "path_length",
                     "raw_path_length", "wall_time_s", "par2_s", "scenario_bucket",
                     "scenario_optimum")
ORDER = ("astar", "mira-prm", "mira-prm:default", "prm", "prm-star", "le-hg-prm", "rrt")
"""Planners first in this order, the others after them by name."""
ALL = "all"
EXACT_TOL = 1e-5
"""Relative deviation of A*'s grid path from the published optimum still called equal: the
HOG single-agent files print the optimum to 6 significant digits (the MAPF files to 8
decimals); tests/grid/test_movingai_optima.py checks every line's printed digits exactly."""


def scenario_records(records: pd.DataFrame) -> pd.DataFrame:
    """The records of scenario missions, with their ratios to the published optimum."""
    check_columns(records, REQUIRED)
    sub = records[records["scenario_optimum"].notna()]
    if sub.empty:
        raise InputError("no record carries a scenario optimum: not a scenario campaign "
                         "(missions: {scenarios: ...})")
    opt = sub["scenario_optimum"].astype(float)
    ok = sub["validated"].astype(bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        subopt = np.where(ok & (opt > 0), sub["path_length"].astype(float) / opt, np.nan)
        raw = np.where(ok & (opt > 0), sub["raw_path_length"].astype(float) / opt, np.nan)
    return sub.assign(bucket=sub["scenario_bucket"].astype(int), subopt=subopt, raw_ratio=raw,
                      validated=ok)


def _stats(part: pd.DataFrame) -> dict:
    """One row's numbers: lines, runs, successes and the ratio and time summaries."""
    good = part[part["validated"]]
    s, r = good["subopt"].dropna(), good["raw_ratio"].dropna()
    return {"maps": part["map_id"].nunique(), "lines": part["mission_id"].nunique(),
            "runs": len(part), "validated": int(part["validated"].sum()),
            "success_pct": 100.0 * part["validated"].mean(),
            "subopt_mean": s.mean() if len(s) else np.nan,
            "subopt_median": s.median() if len(s) else np.nan,
            "subopt_max": s.max() if len(s) else np.nan,
            "raw_mean": r.mean() if len(r) else np.nan,
            "raw_max": r.max() if len(r) else np.nan,
            "time_median_s": part["wall_time_s"].astype(float).median(),
            "par2_mean_s": part["par2_s"].astype(float).mean()}


def bucket_frame(sub: pd.DataFrame) -> pd.DataFrame:
    """Per planner x bucket (and every bucket together, `all`): the numbers of `_stats`."""
    algs = ordered(sub["algorithm"], ORDER)
    buckets = sorted(set(sub["bucket"]))
    rows = []
    for alg in algs:
        mine = sub[sub["algorithm"] == alg]
        for b in [*buckets, ALL]:
            part = mine if b == ALL else mine[mine["bucket"] == b]
            if len(part):
                rows.append({"algorithm": label(alg), "bucket": str(b),
                             **_stats(part)})
    return pd.DataFrame(rows)


def side_by_side(sub: pd.DataFrame) -> pd.DataFrame:
    """One row per bucket (and `all`): each planner's success % and mean suboptimality."""
    algs = ordered(sub["algorithm"], ORDER)
    buckets = sorted(set(sub["bucket"]))
    rows = []
    for b in [*buckets, ALL]:
        part = sub if b == ALL else sub[sub["bucket"] == b]
        row: dict = {"bucket": str(b), "lines": part["mission_id"].nunique()}
        for alg in algs:
            mine = part[part["algorithm"] == alg]
            good = mine[mine["validated"]]["subopt"].dropna()
            name = label(alg)
            row[f"{name} success %"] = 100.0 * mine["validated"].mean() if len(mine) else np.nan
            row[f"{name} subopt"] = good.mean() if len(good) else np.nan
        rows.append(row)
    return pd.DataFrame(rows)


def astar_check(sub: pd.DataFrame) -> str:
    """The note on A*: its grid path (raw) against the published optimum, over every line."""
    a = sub[sub["algorithm"] == "astar"]
    if a.empty:
        return "A*: not in these records"
    dev = (a["raw_ratio"] - 1.0).abs()
    exact = int((dev <= EXACT_TOL).sum())
    worst = dev.max() if dev.notna().any() else np.nan
    return (f"A*: its optimal grid path / published optimum is 1 within {EXACT_TOL:g} "
            f"(relative; the files print optima to 6 significant digits or 8 decimals) on "
            f"{exact} of {a['mission_id'].nunique()} lines, largest |raw/opt - 1| = "
            f"{worst:.2g}; its delivered (shortcut) path: subopt "
            f"{a['subopt'].min():.4f}..{a['subopt'].max():.4f}")


def analyze_scenarios(records: pd.DataFrame, settings: Settings,
                      figures_dir: Path) -> tuple[list[Table], list[Path]]:
    """Success, suboptimality and time per planner and bucket, and the side-by-side table."""
    sub = scenario_records(records)
    cover = settings.counter.coverage(records)
    notes = (cover.note(),
             "subopt: delivered (validated, shortcut) length / the scenario file's optimal "
             "length, over validated runs; the optimum is an 8-connected grid length, so an "
             "any-angle path can be below 1",
             "raw: the planner's path before its shortcut / optimum (A*: its grid path)",
             "bucket b: optima in [4b, 4b + 4); time: median wall time of all runs; PAR-2: "
             f"mean, {settings.par_factor:g} x the {settings.deadline_s:g} s deadline for a "
             "run not validated",
             astar_check(sub))
    fmt = {"success_pct": ".1f", "subopt_mean": ".4f", "subopt_median": ".4f",
           "subopt_max": ".4f", "raw_mean": ".4f", "raw_max": ".4f", "time_median_s": ".4f",
           "par2_mean_s": ".3f"}
    wide = side_by_side(sub)
    wide_fmt = {c: (".1f" if c.endswith("%") else ".4f") for c in wide.columns
                if c not in ("bucket", "lines")}
    tables = [
        Table("scenarios_by_bucket", "Scenario lines: success, suboptimality and time per "
              "planner and bucket", bucket_frame(sub), notes, fmt),
        Table("scenarios_side_by_side", "Scenario lines: planners side by side per bucket "
              "(validated success %, mean suboptimality)", wide, notes[:2] + notes[3:], wide_fmt),
    ]
    return tables, []
