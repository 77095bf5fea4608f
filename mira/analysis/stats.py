"""Statistics over run records: PAR-2, seed aggregation, unit tables, pairing and effects.

Pure functions over pandas frames of run records and numpy arrays (experiments.md sections 4-5);
the bootstraps and tests over the paired unit values are in ``mira.analysis.inference``.

Conventions:
- a *unit* is a map-mission pair within its condition: the columns of ``UNIT_KEYS`` present in
  the frame (pass ``unit_keys`` to choose them explicitly);
- a *method* is a value of the ``algorithm`` column; MIRA is ``"mira-prm"``;
- paired unit tables carry the unit keys and the columns ``baseline`` and ``mira``;
- effects are signed so that a positive value favours MIRA (see ``advantage``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from mira.campaign.spec import DEADLINE_S, PAR_FACTOR, par2  # noqa: F401 (S.par2)

MIRA = "mira-prm"
"""The algorithm name of MIRA-PRM in the records."""

METHOD = "algorithm"
"""The record column that names the method."""

UNIT_KEYS = ("experiment", "condition", "family", "map_id", "mission_id")
"""Columns identifying a unit (those present in a frame are used)."""

FloatArray = np.ndarray


# ---------------------------------------------------------------------------------------------
# Scores and seed aggregation
# ---------------------------------------------------------------------------------------------


def unit_keys_of(df: pd.DataFrame, unit_keys: Sequence[str] | None = None) -> list[str]:
    """The unit key columns: ``unit_keys`` (all required) or the ``UNIT_KEYS`` present."""
    if unit_keys is not None:
        missing = [k for k in unit_keys if k not in df.columns]
        if missing:
            raise KeyError(f"unit key columns missing from the frame: {missing}")
        return list(unit_keys)
    keys = [k for k in UNIT_KEYS if k in df.columns]
    if not keys:
        raise KeyError(f"the frame has none of the unit key columns {UNIT_KEYS}")
    return keys


def _check_unique(df: pd.DataFrame, keys: list[str]) -> None:
    """Raise if two records share the same unit, method and seed."""
    dup = df.duplicated(subset=[*keys, METHOD, "seed"])
    if dup.any():
        raise ValueError(f"{int(dup.sum())} duplicate (unit, {METHOD}, seed) records")


def seed_success(df: pd.DataFrame, unit_keys: Sequence[str] | None = None) -> pd.DataFrame:
    """Per unit and method: seeds run, seeds validated, and ``success`` = their mean."""
    keys = unit_keys_of(df, unit_keys)
    _check_unique(df, keys)
    ok = df.assign(_ok=df["validated"].astype(bool))
    out = (ok.groupby([*keys, METHOD], sort=True, dropna=False)["_ok"]
           .agg(n_seeds="size", n_success="sum").reset_index())
    out["n_success"] = out["n_success"].astype(int)
    out["success"] = out["n_success"] / out["n_seeds"]
    return out


@dataclass(frozen=True)
class RobustSuccess:
    """Robust (all-seed) success per unit and method, with the seed count it was judged on."""

    table: pd.DataFrame
    """Per unit and method: n_seeds, n_success, success, robust (float 0/1)."""
    k: int
    """Configured seeds per unit (observed in the frame unless given)."""
    protocol_k: int | None
    """The protocol's seed count (5 in the archived protocol), if given."""

    @property
    def label(self) -> str:
        """The endpoint actually testable, e.g. ``"3/3"``."""
        return f"{self.k}/{self.k}"

    @property
    def differs_from_protocol(self) -> bool:
        """True when the observed seed count is not the protocol's (its k/k is untestable)."""
        return self.protocol_k is not None and self.k != self.protocol_k


def robust_success(df: pd.DataFrame, k: int | None = None, protocol_k: int | None = None,
                   unit_keys: Sequence[str] | None = None) -> RobustSuccess:
    """Robust success: all ``k`` configured seeds validated (a missing seed is a failure).

    ``k`` defaults to the largest number of seeds observed for any unit and method.
    """
    table = seed_success(df, unit_keys)
    k_obs = int(table["n_seeds"].max()) if len(table) else 0
    k = k_obs if k is None else int(k)
    table["robust"] = (table["n_success"] >= k).astype(float)
    return RobustSuccess(table=table, k=k, protocol_k=protocol_k)


def unit_mean(df: pd.DataFrame, value: str, unit_keys: Sequence[str] | None = None,
              validated_only: bool = False, require_all_seeds: bool = False) -> pd.DataFrame:
    """Per unit and method: the mean of ``value`` over the seeds where it is finite.

    ``validated_only`` treats non-validated runs as missing; ``require_all_seeds`` makes a unit
    missing (NaN) unless every one of its seeds has a finite value.
    """
    keys = unit_keys_of(df, unit_keys)
    _check_unique(df, keys)
    x = df[value].astype(float).where(np.isfinite(df[value].astype(float)))
    if validated_only:
        x = x.where(df["validated"].astype(bool))
    g = df.assign(_x=x).groupby([*keys, METHOD], sort=True, dropna=False)["_x"]
    out = g.agg(["mean", "count", "size"]).reset_index()
    out = out.rename(columns={"mean": value, "count": "n_finite", "size": "n_seeds"})
    if require_all_seeds:
        out.loc[out["n_finite"] < out["n_seeds"], value] = np.nan
    return out


# ---------------------------------------------------------------------------------------------
# Pairing and effects
# ---------------------------------------------------------------------------------------------


def pair_methods(table: pd.DataFrame, column: str, baseline: str, mira: str = MIRA,
                 unit_keys: Sequence[str] | None = None) -> pd.DataFrame:
    """Side-by-side unit values of ``column`` (``baseline``, ``mira``) for units with both."""
    keys = unit_keys_of(table, unit_keys)
    sub = table[table[METHOD].isin([baseline, mira])]
    wide = sub.set_index([*keys, METHOD])[column].astype(float).unstack(METHOD)
    for name in (baseline, mira):
        if name not in wide.columns:
            wide[name] = np.nan
    out = wide[[baseline, mira]].dropna().rename(columns={baseline: "baseline", mira: "mira"})
    out.columns.name = None
    return out.reset_index()


def common_success_pairs(df: pd.DataFrame, baseline: str, value: str, mira: str = MIRA,
                         unit_keys: Sequence[str] | None = None) -> pd.DataFrame:
    """Exact seed pairing: per unit, the medians of ``value`` over seeds validated for both.

    Keeps (unit, seed) where both methods are validated with a finite value; units with no
    such seed drop out. Columns: unit keys, ``n_seeds`` (common seeds), ``baseline``, ``mira``.
    """
    keys = unit_keys_of(df, unit_keys)
    _check_unique(df, keys)
    sub = df[df[METHOD].isin([baseline, mira])]
    x = sub[value].astype(float)
    sub = sub[sub["validated"].astype(bool) & np.isfinite(x)]
    wide = sub.set_index([*keys, "seed", METHOD])[value].astype(float).unstack(METHOD)
    for name in (baseline, mira):
        if name not in wide.columns:
            wide[name] = np.nan
    both = wide[[baseline, mira]].dropna()
    grouped = both.groupby(level=keys, sort=True, dropna=False)
    out = grouped.median().rename(columns={baseline: "baseline", mira: "mira"})
    out.columns.name = None
    out.insert(0, "n_seeds", grouped.size().astype(int))
    return out.reset_index()


def advantage(table: pd.DataFrame, lower_is_better: bool) -> FloatArray:
    """Unit-level paired difference signed to favour MIRA: ``b - mira`` or ``mira - b``."""
    b = table["baseline"].to_numpy(float)
    m = table["mira"].to_numpy(float)
    return b - m if lower_is_better else m - b


def relative_effect(x_b: Any, x_mira: Any) -> float:
    """``E = 100 (mean x_b - mean x_MIRA) / mean x_b`` over the included units (ratio of means)."""
    b = np.asarray(x_b, dtype=float)
    m = np.asarray(x_mira, dtype=float)
    if b.shape != m.shape:
        raise ValueError("x_b and x_mira must be paired (same shape)")
    mb, mm = np.mean(b), np.mean(m)
    return float(100 * (mb - mm) / mb)


def difference_pp(x_mira: Any, x_b: Any) -> float:
    """Difference of mean proportions in percentage points, ``100 (mean MIRA - mean b)``."""
    return float(100 * (np.mean(np.asarray(x_mira, float)) - np.mean(np.asarray(x_b, float))))
