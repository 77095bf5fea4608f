"""What a report shows, gathered by the workspace: plain values, no file access here."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from mira.analysis.tables import Table


@dataclass(frozen=True)
class ReportInputs:
    """Everything one report page is built from."""

    experiment: str
    title: str
    factor: str
    tables: tuple[Table, ...]
    figures: tuple[Path, ...]
    records_used: int
    records_expected: int | None
    records_missing: int
    manifest_sha256: str = ""
    validation_errors: tuple[str, ...] = ()
    validation_warnings: tuple[str, ...] = ()
    results_checked: bool = True
    records: pd.DataFrame = field(default_factory=pd.DataFrame)
    """The analysed records (only their provenance and timing columns are read)."""
    analysis: str = ""
    """Which paper analysis was applied (e.g. exp9)."""
