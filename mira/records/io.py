"""Writing and reading record part files, always through the one schema."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import pyarrow as pa
import pyarrow.parquet as pq

from mira.records.schema import FIELDS, PART_GLOB, SCHEMA, finite_or_none
from mira.util.atomic import write_atomic
from mira.util.vocab import STATUSES

if TYPE_CHECKING:
    import pandas as pd


def _clean_float(value: object, field: pa.Field, key: object) -> float | None:
    x = None if value is None else float(value)
    if x is not None and not math.isfinite(x):
        x = None
    if x is None and not field.nullable:
        raise ValueError(f"record {key}: field '{field.name}' must be a finite number")
    return x


def _clean(rec: dict) -> dict:
    """Check a record against SCHEMA and map NaN/inf to null (in lists too)."""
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


def records_table(records: Iterable[dict]) -> pa.Table:
    """Records as a table with exactly SCHEMA (checked, NaN -> null)."""
    return pa.Table.from_pylist([_clean(r) for r in records], schema=SCHEMA)


def write_part(records: Sequence[dict], path: str | Path) -> None:
    """Write records to one Parquet part file atomically (temp file, then rename)."""
    table = records_table(records)
    write_atomic(path, lambda tmp: pq.write_table(table, tmp, compression="zstd"))


def part_files(records_dir: str | Path) -> list[Path]:
    """The complete part files of a records directory, in name order (temp files excluded)."""
    d = Path(records_dir)
    return sorted(d.glob(PART_GLOB)) if d.is_dir() else []


def _conform(table: pa.Table, schema: pa.Schema) -> pa.Table:
    """Cast a stored table to `schema`; columns an older file lacks become null."""
    cols = []
    for field in schema:
        if field.name in table.column_names:
            cols.append(table.column(field.name).cast(field.type))
        else:
            cols.append(pa.nulls(table.num_rows, field.type))
    return pa.Table.from_arrays(cols, schema=schema)


def read_part(path: str | Path, columns: Sequence[str] | None = None) -> pa.Table:
    """One part file conformed to SCHEMA (or to the selected columns of it)."""
    schema = _select(columns)
    present = set(pq.read_schema(path).names)
    table = pq.read_table(path, columns=[n for n in schema.names if n in present])
    return _conform(table, schema)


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
