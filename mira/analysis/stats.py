"""Statistics over run records: PAR-2, seed aggregation, unit tables, pairing and effects, and
the machine-load check of time comparisons (``load_check``).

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

from mira.records.schema import CPU_COUNT, CPU_WAIT, LOAD_AVG
from mira.util.protocol import DEADLINE_S, PAR_FACTOR, par2  # noqa: F401 (S.par2)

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


# ---------------------------------------------------------------------------------------------
# Machine load behind time comparisons
# ---------------------------------------------------------------------------------------------

LOAD_WAIT_MAX = 0.05
"""A time comparison is flagged when the mean CPU wait share (record column
``cpu_wait_share``: the share of a timed call's wall time spent runnable but waiting for a
CPU, i.e. while more work than CPUs was runnable) of any of its arms exceeds this. It also
bounds how far apart the arms' means can be: wall = CPU time / (1 - wait share), so arms
0.05 apart had their times inflated by about 5% more in one than in the other, enough to
move a ratio of their mean times by that much. On an idle 2-CPU machine running Exp.9 on 2
workers the arms' means were 0.014-0.028; under load 0.3-0.7."""

LOAD_PER_CPU_MAX = 1.0
"""For records without a CPU wait share (a platform without /proc/thread-self/schedstat): a
time comparison is flagged when one of its records ran with a 1-minute load average
(``load_1m``) above this many runnable tasks per CPU (``cpu_count``). The load average is
the weaker figure (it lags by about a minute and counts the campaign's own workers), so it
is used only where the wait share is missing."""

ARM_KEYS = ("condition", METHOD)
"""What makes an arm of a comparison: its condition and method (the columns that vary)."""


@dataclass(frozen=True)
class LoadCheck:
    """The machine load behind a set of records, against the thresholds above."""

    records: int
    """Records checked."""
    known: int
    """Of them, records with a measured CPU wait share or load average (older records have
    neither: unknown load is never flagged)."""
    arm_wait: tuple[tuple[str, float], ...] = ()
    """(arm, mean cpu_wait_share) per arm with a measured share, lowest first."""
    load_per_cpu: float | None = None
    """The highest ``load_1m / cpu_count`` among the records (None when unmeasured)."""
    load_max: float | None = None
    cpus: int | None = None
    """``load_1m`` and ``cpu_count`` of the record with the highest load per CPU."""

    @property
    def wait_spread(self) -> float:
        """Highest minus lowest mean wait share across the arms (0 with fewer than two)."""
        return self.arm_wait[-1][1] - self.arm_wait[0][1] if len(self.arm_wait) > 1 else 0.0

    @property
    def waited(self) -> bool:
        """Some arm's timed calls waited for a CPU for more than LOAD_WAIT_MAX of their time."""
        return bool(self.arm_wait) and self.arm_wait[-1][1] > LOAD_WAIT_MAX

    @property
    def varied(self) -> bool:
        """The arms' mean wait shares are more than LOAD_WAIT_MAX apart."""
        return self.wait_spread > LOAD_WAIT_MAX

    @property
    def overloaded(self) -> bool:
        """Without wait shares: some record's load average exceeded LOAD_PER_CPU_MAX per CPU."""
        return (not self.arm_wait and self.load_per_cpu is not None
                and self.load_per_cpu > LOAD_PER_CPU_MAX)

    @property
    def flagged(self) -> bool:
        """True when time comparisons over these records may be distorted by the load."""
        return self.waited or self.overloaded

    def _waits(self) -> str:
        (lo_arm, lo), (hi_arm, hi) = self.arm_wait[0], self.arm_wait[-1]
        if len(self.arm_wait) == 1:
            return f"mean {CPU_WAIT} {lo:.2f} ({lo_arm})"
        return f"mean {CPU_WAIT} per arm {lo:.2f} ({lo_arm}) to {hi:.2f} ({hi_arm})"

    def summary(self) -> str:
        """One line on the load behind the records, flagged or not (the report's provenance)."""
        if not self.known:
            return (f"not measured ({self.records} records written before {CPU_WAIT} and "
                    f"{LOAD_AVG} were recorded): never flagged")
        parts = [self._waits()] if self.arm_wait else []
        if self.load_max is not None:
            parts.append(f"{LOAD_AVG} up to {self.load_max:.2f} on {self.cpus} CPUs")
        verdict = ("FLAGGED: tables that compare times carry a MACHINE LOAD note" if self.flagged
                   else "within the threshold")
        return (f"{'; '.join(parts)} ({self.known} of {self.records} records measured); "
                f"{verdict} (flag: an arm's mean {CPU_WAIT} above {LOAD_WAIT_MAX:g}; without "
                f"{CPU_WAIT}, {LOAD_AVG} above {LOAD_PER_CPU_MAX:g} per CPU)")

    def note(self) -> str:
        """The table note of a flagged check: what was found, what was measured, the
        threshold."""
        if self.waited:
            found = (f"the timed calls waited for a CPU: {self._waits()}, above "
                     f"{LOAD_WAIT_MAX:g}" + (f", {self.wait_spread:.2f} apart" if self.varied
                                             else ""))
        elif self.overloaded:
            found = (f"{LOAD_AVG} reached {self.load_max:.2f} on {self.cpus} CPUs "
                     f"({self.load_per_cpu:.2f} per CPU, above {LOAD_PER_CPU_MAX:g}; no "
                     f"{CPU_WAIT} recorded)")
        else:
            found = "no flag"
        scope = "" if self.known == self.records else (
            f" (load measured for {self.known} of these {self.records} records)")
        return (f"MACHINE LOAD: the time comparisons here may be distorted: {found}{scope}. "
                f"Measured around each timed call: {CPU_WAIT} = the share of its wall time "
                "the planning thread was runnable but waiting for a CPU (run-queue delay), "
                f"{LOAD_AVG} = the host's 1-minute load average; an arm is a condition x "
                "method. Rerun on an idle machine to compare times")


def _numbers(df: pd.DataFrame, column: str) -> pd.Series:
    """A column as floats (NaN where absent, null or not finite)."""
    if column not in df.columns:
        return pd.Series(np.nan, index=df.index)
    x = pd.to_numeric(df[column], errors="coerce").astype(float)
    return x.where(np.isfinite(x))


def load_check(records: pd.DataFrame, arms: Sequence[str] = ARM_KEYS) -> LoadCheck:
    """The machine load behind ``records``: the mean ``cpu_wait_share`` per arm (the columns
    of ``arms`` present) and the highest load average per CPU. Records without the load
    columns (written before they existed) count as unknown and are never flagged."""
    wait = _numbers(records, CPU_WAIT)
    load, cpus = _numbers(records, LOAD_AVG), _numbers(records, CPU_COUNT)
    per_cpu = load / cpus.where(cpus > 0)
    known = int((wait.notna() | per_cpu.notna()).sum())
    keys = [k for k in arms if k in records.columns and records[k].nunique(dropna=False) > 1]
    arm_wait: list[tuple[str, float]] = []
    if wait.notna().any():
        if keys:
            labels = records[keys].astype(str).agg(" / ".join, axis=1)
            means = wait.groupby(labels).mean().dropna()
            arm_wait = [(str(k), float(v)) for k, v in means.items()]
        else:
            arm_wait = [("all records", float(wait.mean()))]
    arm_wait.sort(key=lambda kv: (kv[1], kv[0]))
    if not per_cpu.notna().any():
        return LoadCheck(len(records), known, tuple(arm_wait))
    at = int(np.nanargmax(per_cpu.to_numpy()))
    return LoadCheck(len(records), known, tuple(arm_wait), float(per_cpu.iloc[at]),
                     float(load.iloc[at]), int(cpus.iloc[at]))
