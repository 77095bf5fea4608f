"""Entry point of `mira analyze`: check the records against the expected keys, dispatch on the
experiment, write the tables (``<out>/tables/*.md|csv|tex``) and figures (``<out>/figures``)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from mira.analysis.compare import analyze_compare
from mira.analysis.scenario_buckets import analyze_scenarios
from mira.analysis.settings import Settings
from mira.analysis.tables import RecordCounter, Table, load_note, to_text, write_table
from mira.errors import InputError
from mira.util.protocol import DEADLINE_S, DEFAULT_PROFILE, PAPER_PROFILE, PAR_FACTOR, RESAMPLES

Analysis = Callable[[pd.DataFrame, Settings, Path], tuple[list[Table], list[Path]]]

BUILT_IN: dict[str, Analysis] = {"compare": analyze_compare, "scenarios": analyze_scenarios,
                                  "movingai-scen": analyze_scenarios}
"""The framework's own analyses (`compare`: Exp.7's per-algorithm table for any planners,
without the paper's numbers; `scenarios`: missions from Moving AI scenario files, per planner
and bucket). Studies, the paper's Exp.1-9 among them (`mira.studies.paper`), add theirs
through the entry-point group ANALYSIS_GROUP."""

ANALYSIS_GROUP = "mira.analyses"
"""Entry-point group of the analyses an installed package provides: name = "module:function",
the function taking (records, Settings, figures_dir) and returning (tables, figure paths)."""


def _entry_points() -> dict[str, metadata.EntryPoint]:
    """The installed analyses by name (the first one of a name wins, in distribution order)."""
    found: dict[str, metadata.EntryPoint] = {}
    for ep in metadata.entry_points(group=ANALYSIS_GROUP):
        found.setdefault(ep.name, ep)
    return found


def analysis_names() -> list[str]:
    """Every analysis a definition can name (`analysis:`): built-in, then installed."""
    return sorted(set(BUILT_IN) | set(_entry_points()))


def get_analysis(name: str) -> Analysis:
    """The analysis called `name`; InputError listing the choices when there is none, or naming
    the entry point that does not load."""
    if name in BUILT_IN:
        return BUILT_IN[name]
    ep = _entry_points().get(name)
    if ep is None:
        raise InputError(f"analysis of {name} is not implemented yet (analyses: "
                         f"{', '.join(analysis_names())}; a definition of your own can name "
                         "one with `analysis: exp9`)")
    try:
        return ep.load()
    except Exception as exc:  # noqa: BLE001 - a broken study is reported, not a traceback
        raise InputError(f"analysis '{name}': entry point {ep.value} in group "
                         f"{ANALYSIS_GROUP} does not load: {exc}") from None


BRIEF_TABLES = 2
"""Tables `mira analyze --brief` prints (the headline ones: Exp.9's Tables 3 and 4)."""


@dataclass(frozen=True)
class AnalysisResult:
    """What an analysis produced: its tables, the files written and the record counts."""

    experiment: str
    out_dir: Path
    tables: tuple[Table, ...]
    table_files: tuple[Path, ...]
    figures: tuple[Path, ...]
    records_used: int
    records_expected: int | None
    records_missing: int

    @property
    def files(self) -> tuple[Path, ...]:
        """Every file written (tables, then figures)."""
        return self.table_files + self.figures

    def text(self) -> str:
        """All tables as terminal text, then the figure paths."""
        parts = [to_text(t) for t in self.tables]
        parts.append("figures:\n" + "".join(f"  {p}\n" for p in self.figures))
        return "\n".join(parts)

    def brief_text(self, headline: int = BRIEF_TABLES) -> str:
        """The first `headline` tables (each analysis lists its headline first) without their
        notes but the machine-load one, then where every table, note and figure was written."""
        parts = []
        for t in self.tables[:headline]:
            load = load_note(t)
            parts.append(to_text(dataclasses.replace(t, notes=() if load is None else (load,))))
        rest = len(self.tables) - min(headline, len(self.tables))
        parts.append(f"{len(self.tables)} tables with their notes ({rest} more than shown) in "
                     f"{self.out_dir / 'tables'}; {len(self.figures)} figures in "
                     f"{self.out_dir / 'figures'}\n")
        return "\n".join(parts)


def method_labels(records: pd.DataFrame) -> pd.DataFrame:
    """Records whose ``algorithm`` names the method: ``algorithm:profile`` for a profile other
    than the algorithm's base one, when the records hold the algorithm under more than one
    profile (a profile then is a method of its own, e.g. ``mira-prm:anytime`` beside
    ``mira-prm``). The base profile is ``paper`` where the records have it (the paper's
    MIRA-PRM keeps the bare name), else ``default``."""
    if "profile" not in records.columns or records.empty:
        return records
    prof = records["profile"].astype(str)
    groups = records.assign(_p=prof).groupby("algorithm")["_p"]
    several = groups.transform("nunique") > 1
    has_paper = groups.transform(lambda p: (p == PAPER_PROFILE).any()).astype(bool)
    base = np.where(has_paper, PAPER_PROFILE, DEFAULT_PROFILE)
    rename = several & (prof != base)
    if not rename.any():
        return records
    algs = records["algorithm"].astype(str).where(~rename,
                                                  records["algorithm"].astype(str) + ":" + prof)
    return records.assign(algorithm=algs)


def _spec_row(key: Any) -> dict:
    """One expected key as a row: a RunSpec's fields with its run_key, or a bare run key."""
    if isinstance(key, str):
        return {"run_key": key}
    if dataclasses.is_dataclass(key) and hasattr(key, "run_key"):
        return {**dataclasses.asdict(key), "run_key": key.run_key}
    raise TypeError(f"an expected key must be a run key or a RunSpec, not {type(key).__name__}")


def expected_frame(expected_keys: Iterable[Any] | None) -> pd.DataFrame | None:
    """The expected keys as a frame (one row per distinct run key), or None."""
    if expected_keys is None:
        return None
    frame = pd.DataFrame([_spec_row(k) for k in expected_keys])
    if frame.empty:
        return pd.DataFrame({"run_key": pd.Series([], dtype=str)})
    return frame.drop_duplicates("run_key").reset_index(drop=True)


def count_present(records: pd.DataFrame, expected: pd.DataFrame) -> int:
    """Expected run keys present among the records (by run_key when the records have it)."""
    if "run_key" in records.columns:
        return int(expected["run_key"].isin(set(records["run_key"])).sum())
    return min(len(records), len(expected))


def record_counter(experiment: str, records: pd.DataFrame, expected_keys: Iterable[Any] | None,
                   allow_incomplete: bool) -> RecordCounter:
    """The counter for the table notes; InputError when records are missing and not allowed."""
    expected = expected_frame(expected_keys)
    if expected is None:
        return RecordCounter()
    present = count_present(records, expected)
    missing = len(expected) - present
    if missing and not allow_incomplete:
        raise InputError(f"{experiment}: {present} of {len(expected)} expected records are "
                         f"present ({missing} missing); finish the campaign or pass "
                         "--allow-incomplete to analyse what there is")
    return RecordCounter(expected, present)


def _settings(protocol: Any, resamples: int | None, seed: int,
              counter: RecordCounter) -> Settings:
    """Analysis settings from the manifest protocol (None: the paper's defaults)."""
    default_b = getattr(protocol, "resamples", None) or RESAMPLES
    b = int(resamples if resamples is not None else default_b)
    if b < 1:
        raise InputError(f"resamples must be a positive integer, got {b}")
    return Settings(deadline_s=float(getattr(protocol, "deadline_s", DEADLINE_S)),
                    par_factor=float(getattr(protocol, "par_factor", PAR_FACTOR)),
                    protocol_k=getattr(protocol, "seeds_per_unit", None), resamples=b,
                    seed=int(seed), counter=counter)


def analyze(experiment: str, records: pd.DataFrame, protocol: Any = None,
            out_dir: str | Path = "analysis", resamples: int | None = None, seed: int = 0,
            allow_incomplete: bool = False,
            expected_keys: Iterable[Any] | None = None) -> AnalysisResult:
    """Analyse one experiment's records into ``out_dir``; InputError for what cannot be done.

    ``protocol``: the manifest's (deadline_s, par_factor, seeds_per_unit, resamples);
    ``resamples`` overrides its bootstrap count; ``expected_keys``: the manifest's RunSpecs or
    run keys (tables then state records used vs expected).
    """
    analysis = get_analysis(experiment)
    if records.empty:
        raise InputError(f"{experiment}: no records to analyse")
    counter = record_counter(experiment, records, expected_keys, allow_incomplete)
    settings = _settings(protocol, resamples, seed, counter)
    out = Path(out_dir)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    tables, figs = analysis(method_labels(records), settings, out / "figures")
    files = [p for t in tables for p in write_table(t, out / "tables")]
    expected = None if counter.expected is None else len(counter.expected)
    missing = 0 if expected is None else expected - counter.present
    return AnalysisResult(experiment, out, tuple(tables), tuple(files), tuple(figs),
                          len(records), expected, missing)
