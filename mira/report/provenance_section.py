"""Provenance of the records behind a report: versions, commits, hosts, run times and the
machine load the runs were timed under."""

from __future__ import annotations

import pandas as pd

from mira.analysis.stats import load_check
from mira.records.schema import CPU_WAIT, LOAD_AVG

VERSION_COLUMNS = (("mira_version", "mira version"), ("git_commit", "git commit"),
                   ("python_version", "Python version"), ("numpy_version", "numpy version"),
                   ("host", "host"))
"""Record column -> label of the distinct values listed with their record counts."""


def distinct_counts(records: pd.DataFrame, column: str) -> str:
    """The column's distinct values with their record counts, most frequent first."""
    if column not in records.columns or records.empty:
        return "n/a"
    counts = records[column].astype("string").fillna("n/a").value_counts()
    return "; ".join(f"{value} ({n} records)" for value, n in counts.items())


def duration_text(seconds: float) -> str:
    """Seconds as a short human duration (e.g. ``1 h 02 min 05 s``, ``4.21 s``)."""
    if seconds != seconds:  # NaN
        return "n/a"
    if seconds < 60:
        return f"{seconds:.2f} s"
    whole = int(round(seconds))
    h, rest = divmod(whole, 3600)
    m, s = divmod(rest, 60)
    return f"{h} h {m:02d} min {s:02d} s" if h else f"{m} min {s:02d} s"


def _dirty(records: pd.DataFrame) -> str:
    """How many records came from a working tree with uncommitted changes."""
    if "git_dirty" not in records.columns or records.empty:
        return "n/a"
    dirty = int(records["git_dirty"].fillna(False).astype(bool).sum())
    return f"{dirty} of {len(records)} records"


def _wall_time(records: pd.DataFrame) -> str:
    """Sum of the runs' wall times."""
    if "wall_time_s" not in records.columns or records.empty:
        return "n/a"
    total = float(pd.to_numeric(records["wall_time_s"], errors="coerce").sum())
    return f"{duration_text(total)} over {len(records)} runs"


def _span(records: pd.DataFrame) -> tuple[str, str]:
    """(first and last start time, the span between them)."""
    if "started_at" not in records.columns or records.empty:
        return "n/a", "n/a"
    started = pd.to_datetime(records["started_at"], utc=True, errors="coerce").dropna()
    if started.empty:
        return "n/a", "n/a"
    first, last = started.min(), started.max()
    fmt = "%Y-%m-%d %H:%M:%S UTC"
    return (f"{first.strftime(fmt)} to {last.strftime(fmt)}",
            duration_text((last - first).total_seconds()))


def provenance_rows(records: pd.DataFrame, manifest_sha256: str = "") -> list[tuple[str, str]]:
    """(label, value) rows of the provenance section."""
    rows = [("manifest_sha256", manifest_sha256 or "n/a")]
    rows += [(label, distinct_counts(records, col)) for col, label in VERSION_COLUMNS]
    rows.append(("uncommitted changes (git_dirty)", _dirty(records)))
    rows.append(("run time (sum of wall_time_s)", _wall_time(records)))
    starts, span = _span(records)
    rows += [("runs started (started_at)", starts), ("span of the start times", span)]
    if not records.empty:
        rows.append((f"machine load ({CPU_WAIT}, {LOAD_AVG})", load_check(records).summary()))
    return rows
