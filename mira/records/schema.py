"""The run record's schema: one pyarrow schema of a row and the names of its columns.

One row per run key. Per-leg quantities (Exp.2's 48 queries, Exp.5's stages) are list columns
of length `n_legs` (legs the planner never reached are padded: success False, reason
`not_planned`, nulls elsewhere); Exp.5's per-event quantities are JSON text in `events`.
Every writer and reader goes through `SCHEMA` (`records.io`). This module imports no planner,
so the analyses can name columns through it cheaply.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import pyarrow as pa

from mira.util.protocol import COUNTER_FIELDS, TIME_PHASES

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
    # plugin: a plug-in planner's identity, canonical JSON {"kind", "target", "version", ...}
    # (the run key includes it); null for the built-in planners.
    _f("plugin", _STR),
    # scenario_bucket, scenario_optimum: a mission taken from a Moving AI scenario file (its
    # line's bucket and published optimal length); null for drawn missions.
    _f("scenario_bucket", _I32), _f("scenario_optimum", _F64),
]
_OUTCOME = [
    _f("status", _STR, False), _f("failure_reason", _STR), _f("validated", _BOOL, False),
    _f("wall_time_s", _F64), _f("par2_s", _F64, False), _f("path_length", _F64),
    # prep_cold_s: the planner's per-map preparation (planners.prepared) built from nothing;
    # prep_warm_s: what this run spent obtaining it (a cache lookup when the map was already
    # prepared in the worker). Both are outside wall_time_s; null in records written before.
    _f("prep_cold_s", _F64), _f("prep_warm_s", _F64),
    _f("reference_length", _F64), _f("ref_ratio", _F64), _f("legs_completed", _I32, False),
    # raw_path_length: the length of the legs the planner's search returned, before its
    # post-processing (the shortcut), summed over successful legs; null when a planner does
    # not report it (or in records written before). A*: its optimal grid path.
    _f("raw_path_length", _F64),
]
VALIDATION_FIELDS = ("collision_cells", "out_of_bounds_cells", "invalid_segments",
                     "goal_mismatches")
LEG_FIELDS = ("leg_success", "leg_failure_reason", "leg_length", "leg_reference_length",
              "leg_nodes_added", "leg_time_s")
PROVENANCE_FIELDS = ("mira_version", "git_commit", "git_dirty", "python_version",
                     "numpy_version", "host", "worker_pid", "started_at")
MEM_GROWTH = "mem_growth_mb"
"""How much the worker's memory grew during the timed call (see the schema comment below)."""
HELD_BYTES = "held_bytes"
"""Bytes of the NumPy arrays the run's result holds after the timed call (see below)."""
LEGACY_NAMES = {"peak_mem_mb": MEM_GROWTH}
"""Old column name -> its name now: record parts written before the rename are read (and old
record dicts written) under the new name. `peak_mem_mb` always held the worker's memory
growth during the call, not the run's own peak, hence the rename."""
LOAD_AVG, CPU_COUNT, CPU_WAIT = "load_1m", "cpu_count", "cpu_wait_share"
LOAD_FIELDS = (LOAD_AVG, CPU_COUNT, CPU_WAIT)
"""The machine-load columns of a record (what they hold: the schema comment below); the
analyses flag the time comparisons over records timed under load (`mira.analysis.stats`:
LOAD_WAIT_MAX, LOAD_PER_CPU_MAX)."""
TIMING_FIELDS = ("wall_time_s", "par2_s", *(f"t_{p}" for p in TIME_PHASES), "leg_time_s",
                 MEM_GROWTH, "prep_cold_s", "prep_warm_s", *LOAD_FIELDS)
"""Fields that vary from one execution of the same key to the next (besides provenance and
the `*_time_s` entries inside `events`)."""

_MEASURES = [
    *[_f(name, _I64) for name in COUNTER_FIELDS],
    *[_f(f"t_{p}", _F64) for p in TIME_PHASES],
    *[_f(name, _I64) for name in VALIDATION_FIELDS],
    _f("min_clearance", _F64),
    # mem_growth_mb (peak_mem_mb before; old parts are read under the new name): MiB the
    # worker process's memory grew during the one timed planning call. On Linux (method
    # "rss-hwm") its resident set: peak RSS (VmHWM, reset via /proc/self/clear_refs just
    # before the call) minus the RSS before, NumPy and numba allocations included. It is
    # growth, not the run's own peak: memory the process already holds (freed by an earlier
    # run and kept by the allocator) and reuses is not counted, so most runs in a warm worker
    # show 0 and a run's figure depends on what ran before it in the worker. Where
    # clear_refs is not writable (method "tracemalloc"): the peak of Python/NumPy
    # allocations above the level before, in a second, untimed planning pass (numba's own
    # allocations unseen). The method is `peak_mem_method` in `diagnostics`; null (and no
    # method) under `mira run --no-memory`.
    _f(MEM_GROWTH, _F64),
    # held_bytes: bytes of the NumPy arrays the planner's returned result holds right after
    # the timed call (delivered legs, and what the planner hands back: the final roadmap's
    # resident nodes and edges for the roadmap planners, its raw paths for IAPF; A*, the
    # RRTs and PRM-Rebuild discard their per-leg structures, so they hold their delivered
    # paths only, and 0 after delivering none), each buffer counted once (views count their
    # base); arrays of the per-map preparation cache (planners.prepared, reported as
    # prep_*_s) and of the map are left out. Deterministic for a key (a content field),
    # measured for every run, memory on or off (a walk of the result, about 0.1 ms); not the
    # planner's working memory during the call, which nothing cheap sees (its node and edge
    # counts are nodes_resident_max and edges). Null for an error record and in records
    # written before.
    _f(HELD_BYTES, _I64),
    # Machine load, measured around the timed planning call (null where the platform has no
    # such figure, and in records written before):
    # load_1m: the host's 1-minute load average (os.getloadavg), the higher of the readings
    #   just before and just after the call; it counts the campaign's own workers too, and
    #   lags (an exponential average over about a minute).
    # cpu_count: the host's CPUs (os.cpu_count), to compare load_1m with.
    # cpu_wait_share: the share of the call's wall time the planning thread was runnable but
    #   waiting for a CPU (the run-queue delay of /proc/thread-self/schedstat over the call's
    #   wall time, Linux): about 0 when a CPU is free for it (Exp.9 on 2 workers, idle 2-CPU
    #   machine: arm means 0.01-0.03), near 0.5 with one other busy process per CPU; a
    #   direct, per-run measure of CPU contention (not of slowdowns while on a CPU, such as a
    #   busy hyperthread sibling or shared caches).
    _f(LOAD_AVG, _F64), _f(CPU_COUNT, _I32), _f(CPU_WAIT, _F64),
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
    bucket: int | None = None
    """A scenario mission's bucket."""
    optimum: float | None = None
    """A scenario mission's published optimal length."""


def columns(*names: str) -> tuple[str, ...]:
    """`names`, checked to be record columns: an analysis that names a column the schema does
    not have (a typo, a renamed field) fails when it is imported."""
    unknown = [n for n in names if n not in FIELDS]
    if unknown:
        raise KeyError(f"not record columns: {', '.join(unknown)}")
    return names


def finite_or_none(x: object) -> float | None:
    """A finite float, or None for None/NaN/inf (how every float field is stored)."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def records_dir(results_dir: str | Path, experiment: str) -> Path:
    """Where an experiment's part files live: `<results_dir>/<experiment>/records`."""
    return Path(results_dir) / experiment / "records"



def content_fields() -> tuple[str, ...]:
    """Fields that must not depend on jobs, order or host (all but timing and provenance)."""
    skip = set(TIMING_FIELDS) | set(PROVENANCE_FIELDS)
    return tuple(f for f in FIELDS if f not in skip)
