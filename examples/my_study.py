"""An example study of your own: one analysis, registered through the entry-point group that
the paper's study (mira/studies/paper/) uses too.

In your package's pyproject.toml:

    [project.entry-points."mira.analyses"]
    success-by-map = "my_study:analyze_success_by_map"

then `analysis: success-by-map` in a definition makes `mira analyze` (and `mira report`) run
it on that campaign's records. An analysis takes (records, Settings, figures_dir) and returns
(tables, figure paths); the framework writes each table as .md, .csv and .tex.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from mira.analysis.labels import label
from mira.analysis.settings import Settings, check_columns
from mira.analysis.tables import Table


def analyze_success_by_map(records: pd.DataFrame, settings: Settings,
                           figures_dir: Path) -> tuple[list[Table], list[Path]]:
    """Validated runs per map and algorithm, as a share of the runs."""
    check_columns(records, ("map_id", "algorithm", "validated"))
    frame = (records.groupby(["map_id", "algorithm"])["validated"]
             .agg(runs="size", validated="sum").reset_index())
    frame["success_pct"] = 100.0 * frame["validated"] / frame["runs"]
    frame["algorithm"] = frame["algorithm"].map(label)
    note = settings.counter.coverage(records).note()
    return [Table("success_by_map", "Validated success per map and algorithm", frame, (note,),
                  {"success_pct": ".1f"})], []
