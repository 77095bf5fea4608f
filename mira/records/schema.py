"""The run record: the one pyarrow schema of a row, and its builders, writer and reader.

One row per run key. Per-leg quantities (Exp.2's 48 queries, Exp.5's stages) are list columns
of length `n_legs` (legs the planner never reached are padded: success False, reason
`not_planned`, nulls elsewhere); Exp.5's per-event quantities are JSON text in `events`.
Every writer and reader goes through `SCHEMA`; non-finite floats become null where a field is
nullable and are refused where it is not.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from mira.planners.base import STATUS_ERROR, STATUSES
from mira.util.atomic import write_atomic

if TYPE_CHECKING:
    import pandas as pd

    from mira.campaign.spec import RunSpec
    from mira.evaluate.mission import Evaluation

SCHEMA_VERSION = "1"
PART_GLOB = "part-*.parquet"
LEG_NOT_PLANNED = "not_planned"
"""`leg_failure_reason` of a leg the planner never reached (it stopped earlier)."""

_I32, _I64, _F64, _STR, _BOOL = pa.int32(), pa.int64(), pa.float64(), pa.string(), pa.bool_()


def _f(name: str, typ: pa.DataType, nullable: bool = True) -> pa.Field:
    return pa.field(name, typ, nullable=nullable)


_IDENTITY = [
    _f("run_key", _STR, False), _f("experiment", _STR, False), _f("condition", _STR, False),
    _f("map_id", _STR, False), _f("family", _STR), _f("mission_id", _STR, False),
    _f("pattern", _STR), _f("n_targets", _I32), _f("algorithm", _STR, False),
    _f("profile", _STR, False), _f("seed", _I64, False), _f("node_ceiling", _I64),
    _f("overrides", _STR, False), _f("sequence", _STR, False), _f("epochs", _I32, False),
    _f("closure", _STR), _f("closure_before_leg", _I32), _f("n_legs", _I32),
]
_OUTCOME = [
    _f("status", _STR, False), _f("failure_reason", _STR), _f("validated", _BOOL, False),
    _f("wall_time_s", _F64), _f("par2_s", _F64, False), _f("path_length", _F64),
    _f("reference_length", _F64), _f("ref_ratio", _F64), _f("legs_completed", _I32, False),
]
COUNTER_FIELDS = ("nodes_initial", "nodes_added", "nodes_resident_max", "edges",
                  "collision_checks", "search_expansions", "refine_rounds")
TIME_PHASES = ("priors", "sampling", "connection", "queries", "refinement", "post")
VALIDATION_FIELDS = ("collision_cells", "out_of_bounds_cells", "invalid_segments",
                     "goal_mismatches")
LEG_FIELDS = ("leg_success", "leg_failure_reason", "leg_length", "leg_reference_length",
              "leg_nodes_added", "leg_time_s")
PROVENANCE_FIELDS = ("mira_version", "git_commit", "git_dirty", "python_version",
                     "numpy_version", "host", "worker_pid", "started_at")
TIMING_FIELDS = ("wall_time_s", "par2_s", *(f"t_{p}" for p in TIME_PHASES), "leg_time_s",
                 "peak_mem_mb")
"""Fields that vary from one execution of the same key to the next (besides provenance and
the `*_time_s` entries inside `events`)."""

_MEASURES = [
    *[_f(name, _I64) for name in COUNTER_FIELDS],
    *[_f(f"t_{p}", _F64) for p in TIME_PHASES],
    *[_f(name, _I64) for name in VALIDATION_FIELDS],
    _f("min_clearance", _F64), _f("peak_mem_mb", _F64),
]
_LEGS = [
    _f("waypoints", pa.list_(pa.list_(pa.list_(_I32)))),
    _f("leg_success", pa.list_(_BOOL)), _f("leg_failure_reason", pa.list_(_STR)),
    _f("leg_length", pa.list_(_F64)), _f("leg_reference_length", pa.list_(_F64)),
    _f("leg_nodes_added", pa.list_(_I64)), _f("leg_time_s", pa.list_(_F64)),
    _f("events", _STR, False), _f("diagnostics", _STR, False),
]
_PROVENANCE = [
    _f("mira_version", _STR), _f("git_commit", _STR), _f("git_dirty", _BOOL),
    _f("python_version", _STR), _f("numpy_version", _STR), _f("host", _STR),
    _f("worker_pid", _I64), _f("started_at", pa.timestamp("us", tz="UTC")),
]

SCHEMA = pa.schema([*_IDENTITY, *_OUTCOME, *_MEASURES, *_LEGS, *_PROVENANCE],
                   metadata={"mira.record_schema": SCHEMA_VERSION})
"""The run-record schema (writer and reader both conform to it)."""

FIELDS: tuple[str, ...] = tuple(SCHEMA.names)


@dataclass(frozen=True)
class RunInfo:
    """What a record needs from the manifest beyond the RunSpec (None when unavailable)."""

    family: str | None = None
    pattern: str | None = None
    n_targets: int | None = None
    n_legs: int | None = None


def records_dir(results_dir: str | Path, experiment: str) -> Path:
    """Where an experiment's part files live: `<results_dir>/<experiment>/records`."""
    return Path(results_dir) / experiment / "records"


# ----------------------------------------------------------------------------- building


def _num(x: object) -> float | None:
    """A finite float, or None for None/NaN/inf."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def to_jsonable(obj: Any) -> Any:
    """Plain-JSON view of planner output: NumPy scalars and arrays unwrapped, NaN/inf -> None."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float):
        return _num(obj)
    return obj


def dumps(obj: Any) -> str:
    """Canonical JSON text (sorted keys, no NaN) for the `events` / `diagnostics` columns."""
    return json.dumps(to_jsonable(obj), sort_keys=True, separators=(",", ":"), allow_nan=False)


def _identity(run: RunSpec, info: RunInfo, node_ceiling: int | None) -> dict:
    return {
        "run_key": run.run_key, "experiment": run.experiment, "condition": run.condition,
        "map_id": run.map_id, "family": info.family, "mission_id": run.mission_id,
        "pattern": info.pattern, "n_targets": info.n_targets, "algorithm": run.algorithm,
        "profile": run.profile, "seed": int(run.seed), "node_ceiling": node_ceiling,
        "overrides": run.overrides, "sequence": run.sequence, "epochs": int(run.epochs),
        "closure": run.closure, "closure_before_leg": run.closure_before_leg,
        "n_legs": info.n_legs,
    }


def _pad(values: list, n: int, fill: object) -> list:
    return values + [fill] * max(0, n - len(values))


def _legs(evaluation: Evaluation) -> dict:
    """Per-leg lists, padded to the mission's leg count."""
    legs = evaluation.result.legs
    n = max(len(evaluation.poses) - 1, len(legs))
    ref = [_num(r.length) for r in evaluation.reference]
    return {
        "waypoints": _pad(evaluation.legs_waypoints(), n, []),
        "leg_success": _pad([bool(leg.success) for leg in legs], n, False),
        "leg_failure_reason": _pad([leg.failure_reason for leg in legs], n, LEG_NOT_PLANNED),
        "leg_length": _pad([_num(leg.length) if leg.success else None for leg in legs], n,
                           None),
        "leg_reference_length": _pad(ref, n, None),
        "leg_nodes_added": _pad([int(leg.nodes_added) for leg in legs], n, None),
        "leg_time_s": _pad([_num(leg.time_s) for leg in legs], n, None),
    }


def _validation(evaluation: Evaluation) -> dict:
    v = evaluation.validation
    out: dict[str, Any] = {name: int(getattr(v, name)) for name in VALIDATION_FIELDS}
    out["min_clearance"] = _num(v.min_clearance)
    return out


def record_from_evaluation(run: RunSpec, info: RunInfo, evaluation: Evaluation, *,
                           par_factor: float, peak_mem_mb: float | None,
                           provenance: dict) -> dict:
    """One record from an evaluated run; PAR-2 recomputed with the manifest's factor."""
    res = evaluation.result
    validated = bool(evaluation.validated)
    wall = float(evaluation.wall_time_s)
    rec = _identity(run, info, evaluation.node_ceiling)
    rec.update(
        status=res.status, failure_reason=res.failure_reason, validated=validated,
        wall_time_s=wall,
        par2_s=wall if validated else par_factor * evaluation.deadline_s,
        path_length=_num(evaluation.path_length),
        reference_length=_num(evaluation.reference_length),
        ref_ratio=_num(evaluation.ref_ratio), legs_completed=int(res.legs_completed),
        **{k: int(v) for k, v in res.counters_dict().items()},
        **{f"t_{p}": _num(getattr(res.times, p)) for p in TIME_PHASES},
        **_validation(evaluation), peak_mem_mb=_num(peak_mem_mb), **_legs(evaluation),
        events=dumps(res.events), diagnostics=dumps(res.diagnostics),
    )
    rec.update({k: provenance.get(k) for k in PROVENANCE_FIELDS})
    return rec


def error_record(run: RunSpec, info: RunInfo, message: str, *, node_ceiling: int | None,
                 deadline_s: float, par_factor: float, provenance: dict,
                 wall_time_s: float | None = None) -> dict:
    """The record of a run that raised: status `error`, the message as failure reason."""
    n = info.n_legs or 0
    rec = {name: None for name in FIELDS}
    rec.update(_identity(run, info, node_ceiling))
    rec.update(
        status=STATUS_ERROR, failure_reason=message, validated=False,
        wall_time_s=_num(wall_time_s), par2_s=par_factor * deadline_s, legs_completed=0,
        waypoints=[[] for _ in range(n)], leg_success=[False] * n,
        leg_failure_reason=[LEG_NOT_PLANNED] * n, leg_length=[None] * n,
        leg_reference_length=[None] * n, leg_nodes_added=[None] * n, leg_time_s=[None] * n,
        events="[]", diagnostics="{}",
    )
    rec.update({k: provenance.get(k) for k in PROVENANCE_FIELDS})
    return rec


# ----------------------------------------------------------------------------- writing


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
            value = None if value is None else [_num(v) for v in value]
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


# ----------------------------------------------------------------------------- reading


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


def content_fields() -> tuple[str, ...]:
    """Fields that must not depend on jobs, order or host (all but timing and provenance)."""
    skip = set(TIMING_FIELDS) | set(PROVENANCE_FIELDS)
    return tuple(f for f in FIELDS if f not in skip)


def strip_event_times(events_json: str) -> str:
    """`events` without its timing entries (keys ending in `_time_s`)."""
    events = json.loads(events_json)
    return dumps([{k: v for k, v in e.items() if not k.endswith("_time_s")} for e in events])


def utc_now() -> datetime:
    """The current time, timezone-aware UTC (the `started_at` of a record)."""
    from datetime import UTC

    return datetime.now(UTC)
