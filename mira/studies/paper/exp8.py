"""Exp.8 (one-factor sensitivity of MIRA-PRM) analysis.

Each condition is one level of one factor (eps, tau0, w_m, B_max), read from the condition
label (``eps=0.05``, ``b_max=60``) or else from the ``overrides`` JSON (``priors.eps``,
``tau0``, ``priors.weights`` [w_g, w_m, w_i], ``b_max_dev``). Per factor x level: mean time,
complete-seed reference ratio, nodes added and seed success. Per factor and endpoint: a
Friedman test across its levels (blocks = missions, seed-aggregated; blocks missing a level
drop out) with Kendall's W = chi2 / (n (k - 1)); Holm across the factors per endpoint.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pandas as pd

from mira.analysis import inference as I
from mira.analysis import stats as S
from mira.analysis.settings import Settings, ordered
from mira.analysis.tables import Table
from mira.studies.paper import development as D
from mira.studies.paper import published_dev as P

FACTOR_NAMES = {"eps": "eps", "priors.eps": "eps", "tau0": "tau0", "w_m": "w_m",
                "b_max": "B_max", "b_max_dev": "B_max", "B_max": "B_max"}
"""Label or override key -> factor."""

ENDPOINTS = (D.TIME_EP, D.RATIO_EP, D.NODES_EP, D.Endpoint("success", "success", "success"))
COLUMNS = ["factor", "level", "default", "condition", "units", "runs", "success_pct",
           "robust_pct", "time_s", "ratio", "ratio_units", "nodes_added", "collision_checks"]
FRIEDMAN_COLUMNS = ["endpoint", "factor", "levels", "blocks", "chi2", "p_value", "kendall_w",
                    "p_holm"]


def from_label(label: str) -> tuple[str, float] | None:
    """(factor, level) from a ``name=value`` condition label."""
    hit = re.fullmatch(r"\s*([A-Za-z_.0-9]+?)\s*=\s*(-?[\d.]+(?:e-?\d+)?)\s*", str(label))
    if not hit or hit.group(1) not in FACTOR_NAMES:
        return None
    return FACTOR_NAMES[hit.group(1)], float(hit.group(2))


def from_overrides(text: object) -> tuple[str, float] | None:
    """(factor, level) from a record's overrides JSON (the first factor key found)."""
    try:
        over = json.loads(text) if isinstance(text, str) else {}
    except json.JSONDecodeError:
        return None
    if "priors.weights" in over and len(over["priors.weights"]) == 3:
        return "w_m", float(over["priors.weights"][1])
    for key in ("priors.eps", "tau0", "b_max_dev"):
        if key in over:
            return FACTOR_NAMES[key], float(over[key])
    return None


def factor_levels(records: pd.DataFrame) -> pd.DataFrame:
    """Per condition: factor and level (label first, then overrides); unknowns dropped."""
    rows = []
    for cond, g in records.groupby("condition", sort=True):
        found = from_label(cond)
        if found is None and "overrides" in g.columns:
            found = from_overrides(g["overrides"].iloc[0])
        if found is not None:
            rows.append({"condition": cond, "factor": found[0], "level": found[1]})
    return pd.DataFrame(rows, columns=["condition", "factor", "level"])


def factor_order(levels: pd.DataFrame) -> list[str]:
    """Factors present, the paper's order first."""
    return ordered(levels["factor"], P.EXP8_LEVELS)


def with_levels(summary: pd.DataFrame, levels: pd.DataFrame) -> pd.DataFrame:
    """The per-condition summary with factor, level and the default flag, in factor order."""
    out = summary.merge(levels, on="condition", how="inner")
    out["default"] = [np.isclose(lv, P.EXP8_DEFAULTS.get(f, np.nan))
                      for f, lv in zip(out["factor"], out["level"], strict=True)]
    rank = {f: i for i, f in enumerate(factor_order(levels))}
    out = out.assign(_r=out["factor"].map(rank)).sort_values(["_r", "level"], kind="stable")
    return out.drop(columns="_r").reset_index(drop=True)


def block_table(units: pd.DataFrame, conditions: list[str], column: str) -> np.ndarray:
    """(missions x levels) unit values of one endpoint, levels in the given order."""
    keys = [k for k in S.unit_keys_of(units) if k != "condition"]
    block = units[keys].astype(str).agg("|".join, axis=1)
    wide = units.assign(_block=block).pivot(index="_block", columns="condition", values=column)
    return wide.reindex(columns=conditions).sort_index().to_numpy(float)


def friedman_row(units: pd.DataFrame, levels: pd.DataFrame, factor: str,
                 ep: D.Endpoint) -> dict:
    """One factor x endpoint Friedman test (NaN when fewer than 3 levels)."""
    lv = levels[levels["factor"] == factor].sort_values("level")
    conds = list(lv["condition"])
    row = {"endpoint": ep.key, "factor": factor, "levels": len(conds), "blocks": 0,
           "chi2": np.nan, "p_value": np.nan, "kendall_w": np.nan, "p_holm": np.nan}
    if len(conds) < 3:
        return row
    res = I.friedman_test(block_table(units[units["condition"].isin(conds)], conds, ep.column))
    row.update(blocks=res.n, chi2=res.statistic, p_value=res.p_value, kendall_w=res.kendall_w)
    return row


def friedman_frame(units: pd.DataFrame, levels: pd.DataFrame) -> pd.DataFrame:
    """Every factor x endpoint test, Holm across the factors within each endpoint."""
    blocks = []
    for ep in ENDPOINTS:
        block = pd.DataFrame([friedman_row(units, levels, f, ep) for f in factor_order(levels)],
                             columns=FRIEDMAN_COLUMNS)
        block["p_holm"] = I.holm(block["p_value"].to_numpy(float))
        blocks.append(block)
    return pd.concat(blocks, ignore_index=True)


def friedman_table(frame: pd.DataFrame, notes: list[str]) -> Table:
    """The Friedman tests with endpoint labels."""
    labels = {ep.key: ep.label for ep in ENDPOINTS}
    shown = frame.assign(endpoint=frame["endpoint"].map(labels))
    return Table("exp8_friedman", "Friedman test across the levels of each factor", shown,
                 tuple(notes), {"chi2": ".4g", "p_value": ".3g", "kendall_w": ".4f",
                                "p_holm": ".3g"})


def analyze_exp8(records: pd.DataFrame, settings: Settings,
                 figures_dir: Path) -> tuple[list[Table], list[Path]]:
    """Exp.8 per factor x level summary, Friedman tests and the paper comparison."""
    D.require(records, ("wall_time_s", "ref_ratio"))
    levels = factor_levels(records)
    prep = D.prepare(records, settings, list(levels["condition"]), [S.MIRA])
    summary = with_levels(prep.summary, levels)
    expected = [f"{f}={v:g}" for f, vs in P.EXP8_LEVELS.items() for v in vs]
    present = [f"{f}={v:g}" for f, v in zip(levels["factor"], levels["level"], strict=True)]
    unknown = sorted(set(prep.conditions) - set(levels["condition"]))
    notes = [prep.coverage.note(), D.seeds_note(prep.units, settings),
             *D.absent_note(present, expected, "factor levels"),
             *(["conditions without a recognised factor (not analysed): "
                + ", ".join(unknown)] if unknown else []),
             "default: the factor's middle level (the default configuration)",
             *D.MEASURE_NOTES]
    tests = friedman_frame(prep.units, levels)
    test_notes = [prep.coverage.note(),
                  "blocks: missions (seed-aggregated unit values; ratio: complete-seed "
                  "missions); a block missing a level drops out",
                  "kendall_w = chi2 / (n (k - 1)); p_holm: Holm across the factors within each "
                  "endpoint",
                  *(["factors with fewer than 3 levels are not testable (n/a)"]
                    if (tests["levels"] < 3).any() else [])]
    tables = [
        D.summary_table("exp8_sensitivity", "Parameter sensitivity: per factor x level",
                        summary, COLUMNS, notes),
        friedman_table(tests, test_notes),
        D.paper_table("Exp.8", P.EXP8_HEADLINES, {"summary": summary, "friedman": tests},
                      prep.coverage),
    ]
    return tables, []
