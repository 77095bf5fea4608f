"""Writing and reading record part files, always through the one schema.

A part file that cannot be used as records (zero bytes, truncated, a corrupted page, or a
foreign Parquet table named like a part) raises `UnreadablePart` naming the file; nothing
reads past it silently. Parts are written with page checksums, which every read verifies, so
a flipped byte in a data page is caught. `quarantine_parts` moves such files aside into
`results/EXP/quarantine/` (kept, never deleted) so a run can resume; the readable parts are
not touched.
"""

from __future__ import annotations

import math
import re
import shutil
from collections.abc import Iterable, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING

import pyarrow as pa
import pyarrow.parquet as pq

from mira.errors import InputError
from mira.records.schema import FIELDS, LEGACY_NAMES, PART_GLOB, SCHEMA, finite_or_none
from mira.util.atomic import write_atomic
from mira.util.folders import RESULTS_DIR
from mira.util.protocol import STATUSES

if TYPE_CHECKING:
    import pandas as pd


def _clean_float(value: object, field: pa.Field, key: object) -> float | None:
    x = None if value is None else float(value)
    if x is not None and not math.isfinite(x):
        x = None
    if x is None and not field.nullable:
        raise ValueError(f"record {key}: field '{field.name}' must be a finite number")
    return x


def _renamed(rec: dict) -> dict:
    """A record dict with its old column names (schema.LEGACY_NAMES) under the new ones."""
    old = [k for k in rec if k in LEGACY_NAMES]
    if not old:
        return rec
    out = {k: v for k, v in rec.items() if k not in LEGACY_NAMES}
    for k in old:
        out.setdefault(LEGACY_NAMES[k], rec[k])
    return out


def _clean(rec: dict) -> dict:
    """Check a record against SCHEMA and map NaN/inf to null (in lists too); a record read
    raw from an older part (old column names) is written under the new names."""
    rec = _renamed(rec)
    key = rec.get("run_key")
    unknown = set(rec) - set(FIELDS)
    if unknown:
        raise ValueError(f"record {key}: unknown field(s) {sorted(unknown)}")
    out = {}
    for field in SCHEMA:
        value = rec.get(field.name)
        if pa.types.is_floating(field.type):
            value = _clean_float(value, field, key)
        elif pa.types.is_list(field.type) and pa.types.is_floating(field.type.value_type):
            value = None if value is None else [finite_or_none(v) for v in value]
        elif value is None and not field.nullable:
            raise ValueError(f"record {key}: field '{field.name}' must not be null")
        out[field.name] = value
    if out["status"] not in STATUSES:
        raise ValueError(f"record {key}: status {out['status']!r} not in {STATUSES}")
    return out


PART_WRITE_OPTIONS = {"compression": "zstd", "write_page_checksum": True,
                      "write_statistics": False}
"""How part files are written: page checksums (verified by every read) and no min/max
statistics (nothing filters on them, and a corrupted statistic would go unnoticed)."""
_MAGIC = b"PAR1"


def records_table(records: Iterable[dict]) -> pa.Table:
    """Records as a table with exactly SCHEMA (checked, NaN -> null)."""
    return pa.Table.from_pylist([_clean(r) for r in records], schema=SCHEMA)


def write_part(records: Sequence[dict], path: str | Path) -> None:
    """Write records to one Parquet part file atomically (temp file, then rename)."""
    table = records_table(records)
    write_atomic(path, lambda tmp: pq.write_table(table, tmp, **PART_WRITE_OPTIONS))


def part_files(records_dir: str | Path) -> list[Path]:
    """The complete part files of a records directory, in name order (temp files excluded)."""
    d = Path(records_dir)
    return sorted(d.glob(PART_GLOB)) if d.is_dir() else []


def _conform(table: pa.Table, schema: pa.Schema) -> pa.Table:
    """Cast a stored table to `schema`; columns an older file lacks become null, and a column
    it holds under an old name (schema.LEGACY_NAMES) is read under the new one."""
    renames = {old: new for old, new in LEGACY_NAMES.items()
               if old in table.column_names and new not in table.column_names}
    if renames:
        table = table.rename_columns([renames.get(n, n) for n in table.column_names])
    cols = []
    for field in schema:
        if field.name in table.column_names:
            cols.append(table.column(field.name).cast(field.type))
        else:
            cols.append(pa.nulls(table.num_rows, field.type))
    return pa.Table.from_arrays(cols, schema=schema)


class UnreadablePart(InputError):
    """A part file that cannot be used as records; the message names the file and the way out."""

    def __init__(self, path: Path, reason: str) -> None:
        self.path, self.reason = Path(path), reason
        super().__init__(f"{self.path}: unreadable record part ({reason}); {repair_hint(path)}")


_READ_ERRORS = (OSError, pa.ArrowException, ValueError, KeyError, TypeError, IndexError)
_CORE = ("run_key", "status")
"""Columns every record part has ever had (an older part may lack later ones: read as null)."""


def _short(exc: BaseException, limit: int = 160) -> str:
    """An exception as one short line (pyarrow messages may span lines)."""
    text = re.sub(r"\s+", " ", str(exc)).strip() or type(exc).__name__
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _foreign(names: Sequence[str]) -> str | None:
    """Why a table with these columns is not a record part (None when it may be one)."""
    unknown = [n for n in names if n not in FIELDS and n not in LEGACY_NAMES]
    missing = [n for n in _CORE if n not in names]
    dupes = sorted({n for n in names if list(names).count(n) > 1})
    if not (unknown or missing or dupes):
        return None
    parts = [f"{what}: {', '.join(cols[:5])}{' ...' if len(cols) > 5 else ''}"
             for what, cols in (("missing record columns", missing),
                                ("columns not in the record schema", unknown),
                                ("duplicated columns", dupes)) if cols]
    return "a foreign table, not run records: " + "; ".join(parts)


def read_part(path: str | Path, columns: Sequence[str] | None = None) -> pa.Table:
    """One part file conformed to SCHEMA (or to the selected columns of it).

    UnreadablePart when the file is not a readable Parquet file (checksums verified, every
    selected value decoded) or is a foreign table (columns outside the record schema, no
    run_key or status column, a type that does not cast, nulls in a non-nullable column).
    Columns an older part lacks are read as null.
    """
    path = Path(path)
    schema = _select(columns)
    try:
        with open(path, "rb") as fh:
            head = fh.read(len(_MAGIC))
        if head != _MAGIC:
            raise ValueError("empty file" if not head else "no Parquet magic bytes at the start")
        present = pq.read_schema(path).names
    except _READ_ERRORS as exc:
        raise UnreadablePart(path, f"not a readable Parquet file: {_short(exc)}") from exc
    foreign = _foreign(present)
    if foreign:
        raise UnreadablePart(path, foreign)
    try:
        wanted = set(schema.names)
        wanted |= {old for old, new in LEGACY_NAMES.items() if new in wanted}
        table = pq.read_table(path, columns=[n for n in present if n in wanted],
                              page_checksum_verification=True)
        table.validate(full=True)
        table = _conform(table, schema)
    except _READ_ERRORS as exc:
        raise UnreadablePart(path, f"not a readable Parquet file: {_short(exc)}") from exc
    nulls = [f.name for f in schema if not f.nullable and f.name in present
             and table.column(f.name).null_count]
    if nulls:
        raise UnreadablePart(path, "a foreign table, not run records: nulls in required "
                                   f"column(s) {', '.join(nulls[:5])}")
    return table


def part_columns(path: str | Path) -> list[str]:
    """The columns a part file holds (an older part may lack some of SCHEMA's)."""
    return pq.read_schema(path).names


def part_problem(path: str | Path) -> str | None:
    """Why a part file cannot be used as records (every column read), None when it can."""
    try:
        read_part(path)
    except UnreadablePart as exc:
        return exc.reason
    return None


def bad_parts(records_dir: str | Path) -> list[tuple[Path, str]]:
    """(path, reason) of every part file in `records_dir` that cannot be used as records."""
    out = []
    for path in part_files(records_dir):
        reason = part_problem(path)
        if reason is not None:
            out.append((path, reason))
    return out


QUARANTINE_DIR = "quarantine"
"""Beside `records/`: where `quarantine_parts` (`mira repair`) moves unusable part files."""
QUARANTINE_LOG = "quarantine.log"


def quarantine_dir(records_dir: str | Path) -> Path:
    """`results/EXP/quarantine` for `results/EXP/records`."""
    return Path(records_dir).parent / QUARANTINE_DIR


def repair_hint(part_or_records: str | Path) -> str:
    """The way out, for messages: the `mira repair` command of the part's experiment."""
    p = Path(part_or_records)
    records = p if p.name == "records" else p.parent
    if records.name != "records":  # not a results/EXP/records folder
        return f"move the file out of {records} (keep it) and write its records again"
    results, experiment = records.parent.parent, records.parent.name
    opt = "" if results == RESULTS_DIR else f" --results-dir {results}"
    return (f"run `mira repair {experiment}{opt}` to move unreadable parts to "
            f"{quarantine_dir(records)}/ (kept, nothing deleted), then `mira run "
            f"{experiment}{opt}` reruns their keys")


def results_layout_problem(results_dir: str | Path, experiment: str) -> str | None:
    """A message when the results folder, `<exp>/` or `<exp>/records` exists but is not a
    directory (None when each is a directory or absent)."""
    results = Path(results_dir)
    for p in (results, results / experiment, results / experiment / "records"):
        if p.exists() and not p.is_dir():
            what = "results folder" if p == results else f"results of {experiment}"
            return f"{p}: the {what} is a file, not a folder"
        if not p.exists():
            return None
    return None


def _records_of(results_dir: str | Path, experiment: str) -> Path:
    """results/EXP/records; InputError when a results path is a file."""
    problem = results_layout_problem(results_dir, experiment)
    if problem:
        raise InputError(problem)
    return Path(results_dir) / experiment / "records"


def _unusable(records: Path, bad: list[tuple[Path, str]]) -> InputError:
    """The error naming the unusable part files and `mira repair`."""
    shown = "; ".join(f"{p} ({reason})" for p, reason in bad[:3])
    more = f" (+{len(bad) - 3} more)" if len(bad) > 3 else ""
    return InputError(f"{len(bad)} record part file(s) cannot be read: {shown}{more}; "
                      f"{repair_hint(records)}")


def require_usable_results(results_dir: str | Path, experiment: str) -> None:
    """InputError, naming the file and the way out, when an experiment's results cannot be
    read: a results path that is a file, or part files that are unreadable or foreign."""
    records = _records_of(results_dir, experiment)
    bad = bad_parts(records)
    if bad:
        raise _unusable(records, bad)


def read_usable_records(results_dir: str | Path, experiment: str) -> pa.Table:
    """`require_usable_results` and `read_records` in one read of each part file: every
    record of the experiment, or the same InputError."""
    records = _records_of(results_dir, experiment)
    tables, bad = [], []
    for path in part_files(records):
        try:
            tables.append(read_part(path))
        except UnreadablePart as exc:
            bad.append((path, exc.reason))
    if bad:
        raise _unusable(records, bad)
    return pa.concat_tables(tables) if tables else SCHEMA.empty_table()


def _free_name(directory: Path, name: str) -> Path:
    """`directory/name`, or `stem.N.suffix` with the first N that does not exist yet."""
    dest = directory / name
    n = 1
    while dest.exists() or dest.is_symlink():
        stem, dot, suffix = name.partition(".")
        dest = directory / f"{stem}.{n}{dot}{suffix}"
        n += 1
    return dest


def quarantine_parts(records_dir: str | Path) -> list[tuple[Path, Path, str]]:
    """Move every unusable part file of `records_dir` into `quarantine_dir` (never over an
    existing file; a line per file in its `quarantine.log`); (from, to, reason) per move.

    Readable parts are not touched. Call under the experiment's run lock.
    """
    moved = []
    qdir = quarantine_dir(records_dir)
    for path, reason in bad_parts(records_dir):
        qdir.mkdir(parents=True, exist_ok=True)
        dest = _free_name(qdir, path.name)
        shutil.move(str(path), str(dest))
        stamp = datetime.now(UTC).isoformat(timespec="seconds")
        with open(qdir / QUARANTINE_LOG, "a", encoding="utf-8") as log:
            log.write(f"{stamp}\t{path}\t{dest.name}\t{reason}\n")
        moved.append((path, dest, reason))
    return moved


def _select(columns: Sequence[str] | None) -> pa.Schema:
    if columns is None:
        return SCHEMA
    unknown = [c for c in columns if c not in FIELDS]
    if unknown:
        raise ValueError(f"unknown record column(s): {', '.join(unknown)}")
    return pa.schema([SCHEMA.field(c) for c in columns], metadata=SCHEMA.metadata)


def read_records(records_dir: str | Path, columns: Sequence[str] | None = None) -> pa.Table:
    """Every record in `records_dir/part-*.parquet` as one table (empty with SCHEMA if none)."""
    tables = [read_part(p, columns) for p in part_files(records_dir)]
    if not tables:
        return _select(columns).empty_table()
    return pa.concat_tables(tables)


def read_frame(records_dir: str | Path, columns: Sequence[str] | None = None) -> pd.DataFrame:
    """`read_records` as a pandas DataFrame (for the analysis layer)."""
    return read_records(records_dir, columns).to_pandas()
