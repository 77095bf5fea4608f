"""Run a frozen campaign: one run key at a time per process, fanned out with joblib, resumable.

On disk, `<results_dir>/<experiment>/records/part-<n>.parquet` hold one row per run key
(`mira.records.schema.SCHEMA`). Each part is written atomically (temp file, then rename), so a
part is complete or absent. A lock file (`<experiment>/.run.lock`, `flock`, released by the
kernel when the process dies) keeps two runners off the same directory.

Resume: keys already recorded are skipped. Retry (`retry_errors`): before rerunning, the
`error` rows of the keys about to rerun are removed from their part files (each rewrite
atomic); the new rows go into new parts. At no moment does a key exist twice: a crash after
the removal leaves those keys missing, and the next resume runs them like any other.

Fan-out: joblib `Parallel(return_as="generator_unordered")` over guided chunks of runs (each
task carries only its maps and missions); records are written in parts of `batch_size` as
chunks arrive. Ctrl-C or a dead worker: what already arrived is flushed, only the chunks in
flight are lost (they rerun on resume). A SIGKILL of the runner loses the unwritten buffer;
a temp file it leaves is removed by the next run.

Timing: each process runs one key at a time (a process-wide lock, so dask worker threads
cannot overlap), after `warm_up()`. Peak memory comes from a second, untimed planning pass of
the same key under `tracemalloc` (planners are deterministic given the key's RNG), so tracing
never slows the timed pass.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import re
import sys
import threading
import time
import tracemalloc
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from mira.campaign.spec import SEQUENCE_MISSION, SEQUENCE_PATROL, Protocol, RunSpec
from mira.errors import InputError
from mira.evaluate.mission import evaluate_mission, map_versions, merge_reports
from mira.grid.occupancy import OccupancyGrid
from mira.planners.base import STATUS_ERROR, STATUS_OK, STATUSES, Budget, MapUpdate
from mira.planners.registry import REGISTRY, get_spec
from mira.records.build import error_record, record_from_evaluation, utc_now
from mira.records.io import part_files, read_part, write_part
from mira.records.schema import RunInfo, records_dir
from mira.util.atomic import write_atomic
from mira.util.provenance import provenance
from mira.validate.validator import ValidationReport, validate_mission
from mira.warmup import warm_up

if TYPE_CHECKING:
    from mira.campaign.manifest import Manifest

try:  # POSIX advisory locks; elsewhere the runner works without the guard
    import fcntl
except ImportError:  # pragma: no cover
    fcntl = None  # type: ignore[assignment]

BATCH_SIZE = 200
"""Records per part file (a part is also written every FLUSH_INTERVAL_S)."""
FLUSH_INTERVAL_S = 30.0
MAX_CHUNK = 32
PROGRESS_INTERVAL_S = 30.0
_PART_RE = re.compile(r"^part-(\d+)\.parquet$")
_RUN_LOCK = threading.Lock()


# ----------------------------------------------------------------------------- one run


def patrol_poses(poses: np.ndarray, epochs: int) -> np.ndarray:
    """The closed patrol over `poses`, `epochs` times: epochs x len(poses) legs (Exp.2)."""
    poses = np.asarray(poses, dtype=np.int64).reshape(-1, 2)
    return np.vstack([np.tile(poses, (int(epochs), 1)), poses[:1]])


def run_poses(mission_poses: np.ndarray, run: RunSpec) -> np.ndarray:
    """The pose sequence a run plans: the mission's legs once, or its closed patrol."""
    if run.sequence == SEQUENCE_MISSION:
        return np.asarray(mission_poses, dtype=np.int64).reshape(-1, 2)
    if run.sequence == SEQUENCE_PATROL:
        return patrol_poses(mission_poses, run.epochs)
    raise InputError(f"run {run.run_key}: unknown sequence '{run.sequence}' "
                     f"(choose from: {SEQUENCE_MISSION}, {SEQUENCE_PATROL})")


def run_updates(frozen_map: Any, run: RunSpec) -> list[MapUpdate]:
    """The run's closure event as a MapUpdate list (empty without a closure)."""
    if not run.closure:
        return []
    if run.closure not in frozen_map.closures:
        raise InputError(f"run {run.run_key}: closure '{run.closure}' is not defined on map "
                         f"'{run.map_id}' (has: {', '.join(sorted(frozen_map.closures))})")
    if run.closure_before_leg is None:
        raise InputError(f"run {run.run_key}: closure '{run.closure}' has no "
                         "closure_before_leg")
    cells = frozen_map.closures[run.closure]
    return [MapUpdate(int(run.closure_before_leg), cells, run.closure)]


def _inputs(manifest: Any, run: RunSpec) -> tuple[Any, np.ndarray, list[MapUpdate]]:
    """(frozen map, poses, updates) of a run; InputError naming a missing map or mission."""
    if run.map_id not in manifest.maps:
        raise InputError(f"run {run.run_key}: map id '{run.map_id}' is not in the manifest")
    if run.mission_id not in manifest.missions:
        raise InputError(f"run {run.run_key}: mission id '{run.mission_id}' is not in the "
                         "manifest")
    fmap = manifest.maps[run.map_id]
    return fmap, run_poses(manifest.missions[run.mission_id].poses, run), run_updates(fmap, run)


def run_info(manifest: Any, run: RunSpec) -> RunInfo:
    """Manifest facts a record carries (whatever is available when the run is broken)."""
    fmap, mission = manifest.maps.get(run.map_id), manifest.missions.get(run.mission_id)
    n_legs = None
    if mission is not None:
        with contextlib.suppress(InputError, ValueError):
            n_legs = len(run_poses(mission.poses, run)) - 1
    return RunInfo(
        family=getattr(fmap, "family", None),
        pattern=getattr(mission, "pattern", None),
        n_targets=None if mission is None else int(mission.n_targets),
        n_legs=n_legs,
    )


def recorded_ceiling(run: RunSpec) -> int | None:
    """The ceiling a record carries: None for ceiling-exempt planners (as evaluate does)."""
    spec = REGISTRY.get(run.algorithm)
    return None if spec is not None and not spec.honours_ceiling else run.node_ceiling


@contextlib.contextmanager
def traced_peak() -> Iterator[list[int]]:
    """Trace allocations in the block; the yielded list holds its peak bytes afterwards."""
    was_tracing = tracemalloc.is_tracing()
    if not was_tracing:
        tracemalloc.start()
    base = tracemalloc.get_traced_memory()[0]
    tracemalloc.reset_peak()
    out = [0]
    try:
        yield out
    finally:
        out[0] = max(0, tracemalloc.get_traced_memory()[1] - base)
        if not was_tracing:
            tracemalloc.stop()


def peak_planning_mb(grid: OccupancyGrid, poses: np.ndarray, run: RunSpec, deadline_s: float,
                     updates: Sequence[MapUpdate]) -> float:
    """Peak Python/NumPy memory (MiB) of planning the run once more, untimed, under tracing."""
    spec = get_spec(run.algorithm)
    planner = spec.factory(run.profile, run.overrides_dict())
    budget = Budget(node_ceiling=run.node_ceiling if spec.honours_ceiling else None)
    fresh = OccupancyGrid(grid.free, grid.resolution, grid.name, dict(grid.meta))
    kwargs = {"updates": updates} if updates else {}
    rng = run.rng()
    with traced_peak() as peak:
        planner.plan_mission(fresh, poses, rng, budget, time.perf_counter() + deadline_s,
                             **kwargs)
    return peak[0] / 2**20


def _message(exc: BaseException) -> str:
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def run_one(manifest: Manifest, run: RunSpec, measure_memory: bool = False) -> dict:
    """Evaluate one run key and return its record; an exception becomes an `error` record."""
    with _RUN_LOCK:
        warm_up()
        prov = provenance()
        prov["started_at"] = utc_now()
        proto: Protocol = manifest.protocol
        info = run_info(manifest, run)
        try:
            fmap, poses, updates = _inputs(manifest, run)
            evaluation = evaluate_mission(
                fmap.grid, poses, run.algorithm, run.rng(), seed=run.seed,
                node_ceiling=run.node_ceiling, deadline_s=proto.deadline_s,
                par_factor=proto.par_factor, profile=run.profile,
                overrides=run.overrides_dict(), updates=updates)
        except Exception as exc:  # noqa: BLE001 - a broken run must not end the campaign
            return error_record(run, info, _message(exc), node_ceiling=recorded_ceiling(run),
                                deadline_s=proto.deadline_s, par_factor=proto.par_factor,
                                provenance=prov)
        peak = None
        if measure_memory:
            with contextlib.suppress(Exception):
                peak = peak_planning_mb(fmap.grid, poses, run, proto.deadline_s, updates)
        return record_from_evaluation(run, info, evaluation, par_factor=proto.par_factor,
                                      peak_mem_mb=peak, provenance=prov)


# ----------------------------------------------------------------------------- tasks


@dataclass(frozen=True)
class RunContext:
    """The part of a manifest a task needs (its maps and missions): small to ship."""

    experiment: str
    protocol: Protocol
    maps: dict
    missions: dict


@dataclass(frozen=True)
class Task:
    """A chunk of runs executed by one worker, one after the other."""

    context: RunContext
    runs: tuple[RunSpec, ...]
    measure_memory: bool = False


def run_task(task: Task) -> list[dict]:
    """Worker entry point: the records of a chunk of runs."""
    return [run_one(task.context, run, task.measure_memory) for run in task.runs]


def _bare_map(fmap: Any) -> Any:
    """The frozen map with a cache-free grid (no clearance/components arrays pickled)."""
    if not dataclasses.is_dataclass(fmap):
        return fmap
    g = fmap.grid
    return dataclasses.replace(fmap, grid=OccupancyGrid(g.free, g.resolution, g.name,
                                                        dict(g.meta)))


def _context(manifest: Any, runs: Sequence[RunSpec]) -> RunContext:
    map_ids = {r.map_id for r in runs}
    mission_ids = {r.mission_id for r in runs}
    return RunContext(
        experiment=manifest.experiment, protocol=manifest.protocol,
        maps={k: _bare_map(v) for k, v in manifest.maps.items() if k in map_ids},
        missions={k: v for k, v in manifest.missions.items() if k in mission_ids},
    )


def chunk_sizes(n_runs: int, workers: int, chunk_size: int | None = None) -> list[int]:
    """Task sizes: fixed `chunk_size`, else guided (remaining / (4 x workers), at most
    MAX_CHUNK), so tasks shrink toward the end and no worker idles long at the tail."""
    sizes, left = [], n_runs
    while left > 0:
        size = chunk_size or min(MAX_CHUNK, math.ceil(left / (4 * max(1, workers))))
        size = max(1, min(size, left))
        sizes.append(size)
        left -= size
    return sizes


def make_tasks(manifest: Any, runs: Sequence[RunSpec], workers: int,
               chunk_size: int | None = None, measure_memory: bool = False) -> list[Task]:
    """Chunks of runs grouped by map and mission, each with only the context it needs."""
    ordered = sorted(runs, key=lambda r: (r.map_id, r.mission_id))
    tasks, start = [], 0
    for size in chunk_sizes(len(ordered), workers, chunk_size):
        chunk = tuple(ordered[start:start + size])
        tasks.append(Task(_context(manifest, chunk), chunk, measure_memory))
        start += size
    return tasks


# ----------------------------------------------------------------------------- on disk


@contextlib.contextmanager
def exclusive(lock_path: Path) -> Iterator[None]:
    """Hold the experiment's run lock; InputError when another runner holds it."""
    lock_path.parent.mkdir(parents=True, exist_ok=True)
    with open(lock_path, "a") as fh:
        if fcntl is not None:
            try:
                fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise InputError(f"{lock_path}: another `mira run` is writing these results; "
                                 "wait for it to finish") from None
        yield


def remove_stale_temps(out_dir: Path) -> int:
    """Delete temp files a killed writer left behind (only safe under the run lock)."""
    if not out_dir.is_dir():
        return 0
    stale = list(out_dir.glob(".part-*.tmp"))
    for p in stale:
        p.unlink(missing_ok=True)
    return len(stale)


def scan_keys(out_dir: Path) -> dict[str, list[tuple[Path, str]]]:
    """run_key -> [(part file, status)] for every row on disk."""
    found: dict[str, list[tuple[Path, str]]] = {}
    for path in part_files(out_dir):
        table = pq.read_table(path, columns=["run_key", "status"])
        for key, status in zip(table.column("run_key").to_pylist(),
                               table.column("status").to_pylist(), strict=True):
            found.setdefault(key, []).append((path, status))
    return found


def drop_rows(out_dir: Path, keys: set[str], on_disk: dict[str, list[tuple[Path, str]]]
              ) -> int:
    """Remove the rows of `keys` from their part files (each rewrite atomic); rows removed."""
    paths = sorted({p for k in keys for p, _ in on_disk.get(k, [])})
    removed = 0
    for path in paths:
        table = pq.read_table(path)
        drop = pc.is_in(table.column("run_key"), value_set=pa.array(sorted(keys)))
        kept = table.filter(pc.invert(drop))
        removed += table.num_rows - kept.num_rows
        if kept.num_rows == 0:
            path.unlink()
        else:
            write_atomic(path, lambda tmp, t=kept: pq.write_table(t, tmp, compression="zstd"))
    return removed


class PartWriter:
    """Buffers records and writes them as numbered part files, atomically."""

    def __init__(self, out_dir: Path, batch_size: int = BATCH_SIZE,
                 interval_s: float = FLUSH_INTERVAL_S) -> None:
        """Start numbering after the highest existing part."""
        self.out_dir = out_dir
        self.batch_size = max(1, int(batch_size))
        self.interval_s = interval_s
        numbers = [int(m.group(1)) for p in part_files(out_dir)
                   if (m := _PART_RE.match(p.name))]
        self.next_index = max(numbers, default=0) + 1
        self.buffer: list[dict] = []
        self.parts_written = 0
        self.last_flush = time.monotonic()

    def add(self, records: Iterable[dict]) -> None:
        """Buffer records; write a part when the batch is full or the interval has passed."""
        self.buffer.extend(records)
        while len(self.buffer) >= self.batch_size:
            self._write(self.batch_size)
        if self.buffer and time.monotonic() - self.last_flush >= self.interval_s:
            self.flush()

    def flush(self) -> None:
        """Write whatever is buffered as the next part file."""
        if self.buffer:
            self._write(len(self.buffer))

    def _write(self, n: int) -> None:
        path = self.out_dir / f"part-{self.next_index:06d}.parquet"
        write_part(self.buffer[:n], path)
        self.buffer = self.buffer[n:]
        self.next_index += 1
        self.parts_written += 1
        self.last_flush = time.monotonic()


# ----------------------------------------------------------------------------- progress


def _clock(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "--:--"
    s = int(round(seconds))
    if s >= 3600:
        return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"
    return f"{s // 60}:{s % 60:02d}"


class Progress:
    """A \\r progress bar with rate and ETA on a TTY; a line every 30 s otherwise."""

    def __init__(self, label: str, total: int, enabled: bool = True,
                 stream: IO[str] | None = None) -> None:
        """`total` runs to go; nothing is printed when disabled."""
        self.stream = stream or sys.stderr
        self.label, self.total, self.enabled = label, total, enabled and total > 0
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.done = self.errors = 0
        self.t0 = self.last = time.monotonic()

    def _line(self) -> str:
        elapsed = max(time.monotonic() - self.t0, 1e-9)
        rate = self.done / elapsed
        eta = (self.total - self.done) / rate if rate > 0 else math.inf
        frac = self.done / self.total
        bar = "#" * int(24 * frac) + "." * (24 - int(24 * frac))
        return (f"{self.label} [{bar}] {self.done}/{self.total} {100 * frac:5.1f}% "
                f"{rate:.1f} run/s ETA {_clock(eta)} errors {self.errors}")

    def update(self, records: Sequence[dict]) -> None:
        """Count finished records and redraw (TTY: at most 10 Hz)."""
        self.done += len(records)
        self.errors += sum(r["status"] == STATUS_ERROR for r in records)
        if not self.enabled:
            return
        now = time.monotonic()
        if self.tty and (now - self.last >= 0.1 or self.done == self.total):
            self.stream.write("\r" + self._line())
            self.stream.flush()
            self.last = now
        elif not self.tty and now - self.last >= PROGRESS_INTERVAL_S:
            self.stream.write(self._line() + "\n")
            self.stream.flush()
            self.last = now

    def close(self) -> None:
        """End the bar (TTY) or print the final line."""
        if self.enabled:
            self.stream.write(("\r" if self.tty else "") + self._line() + "\n")
            self.stream.flush()


# ----------------------------------------------------------------------------- fan-out


@contextlib.contextmanager
def parallel_backend(backend: str, address: str | None, jobs: int) -> Iterator[tuple[int, int]]:
    """Configure joblib's backend; yields (n_jobs for Parallel, worker count for chunking)."""
    from joblib import cpu_count, parallel_config

    if backend != "dask":
        workers = cpu_count() if jobs < 0 else max(1, jobs)
        with parallel_config(backend=backend):
            yield jobs, workers
        return
    try:
        import distributed
    except ImportError:
        raise InputError("--backend dask needs the dask extra: pip install 'mira[dask]'") from None
    with contextlib.ExitStack() as stack:
        if address:
            client = stack.enter_context(distributed.Client(address))
        else:
            n = max(1, jobs if jobs > 0 else cpu_count())
            client = stack.enter_context(distributed.Client(
                n_workers=n, threads_per_worker=1, processes=True))
        workers = max(1, sum(client.nthreads().values()))
        with parallel_config(backend="dask"):
            yield -1, workers


@dataclass
class RunSummary:
    """What a `run_campaign` call did."""

    planned: int
    """Runs selected from the manifest (after the algorithm filter)."""
    skipped_done: int
    """Selected runs already recorded (not rerun)."""
    ran: int
    """Runs executed by this call (after `limit`)."""
    errors: int
    """Of those, runs that ended with status `error`."""
    wall_s: float
    retried: int = 0
    """Error records removed so their keys could rerun."""
    parts_written: int = 0
    records_dir: Path | None = field(default=None)


def _as_manifest(manifest: Manifest | str | Path) -> Manifest:
    if isinstance(manifest, str | Path):
        from mira.campaign.manifest import load_manifest

        return load_manifest(Path(manifest))
    return manifest


def select_runs(manifest: Manifest, algorithms: Sequence[str] | None) -> list[RunSpec]:
    """The manifest's runs (first of each key), optionally only some algorithms."""
    first: dict[str, RunSpec] = {}
    for r in manifest.runs:
        first.setdefault(r.run_key, r)
    runs = list(first.values())
    if not algorithms:
        return runs
    present = sorted({r.algorithm for r in runs})
    unknown = [a for a in algorithms if a not in present]
    if unknown:
        raise InputError(f"--algorithm {', '.join(unknown)}: not run by experiment "
                         f"'{manifest.experiment}' (it runs: {', '.join(present)})")
    return [r for r in runs if r.algorithm in set(algorithms)]


def _pending(selected: list[RunSpec], on_disk: dict, retry_errors: bool,
             limit: int | None) -> tuple[list[RunSpec], set[str]]:
    """Runs to execute now, and the recorded error keys among them to supersede."""
    def rerun(key: str) -> bool:
        rows = on_disk.get(key)
        return not rows or (retry_errors and all(s == STATUS_ERROR for _, s in rows))

    todo = [r for r in selected if rerun(r.run_key)]
    if limit is not None:
        todo = todo[:max(0, int(limit))]
    return todo, {r.run_key for r in todo if r.run_key in on_disk}


def _stream(manifest: Manifest, todo: list[RunSpec], *, jobs: int, backend: str,
            address: str | None, chunk_size: int | None, measure_memory: bool,
            sink: PartWriter, bar: Progress) -> int:
    """Execute `todo` in parallel, writing records as they arrive; returns the error count."""
    from joblib import Parallel, delayed

    errors = 0
    with parallel_backend(backend, address, jobs) as (n_jobs, workers):
        tasks = make_tasks(manifest, todo, workers, chunk_size, measure_memory)
        results = Parallel(n_jobs=n_jobs, return_as="generator_unordered")(
            delayed(run_task)(t) for t in tasks)
        try:
            for records in results:
                sink.add(records)
                bar.update(records)
                errors += sum(r["status"] == STATUS_ERROR for r in records)
        finally:
            sink.flush()
            with contextlib.suppress(Exception):
                results.close()
    return errors


def run_campaign(manifest: Manifest | str | Path, results_dir: str | Path, *, jobs: int = 2,
                 backend: str = "loky", address: str | None = None, limit: int | None = None,
                 algorithms: Sequence[str] | None = None, retry_errors: bool = False,
                 progress: bool = True, batch_size: int = BATCH_SIZE,
                 chunk_size: int | None = None, measure_memory: bool = True) -> RunSummary:
    """Run every not-yet-recorded key of a manifest in parallel, resuming what is on disk."""
    t0 = time.perf_counter()
    manifest = _as_manifest(manifest)
    selected = select_runs(manifest, algorithms)
    out_dir = records_dir(results_dir, manifest.experiment)
    with exclusive(out_dir.parent / ".run.lock"):
        remove_stale_temps(out_dir)
        on_disk = scan_keys(out_dir)
        todo, supersede = _pending(selected, on_disk, retry_errors, limit)
        retried = drop_rows(out_dir, supersede, on_disk) if supersede else 0
        sink = PartWriter(out_dir, batch_size)
        bar = Progress(f"mira run {manifest.experiment}", len(todo), progress)
        errors = 0
        try:
            if todo:
                errors = _stream(manifest, todo, jobs=jobs, backend=backend, address=address,
                                 chunk_size=chunk_size, measure_memory=measure_memory,
                                 sink=sink, bar=bar)
        finally:
            bar.close()
    skipped = sum(1 for r in selected if r.run_key in on_disk and r.run_key not in supersede)
    return RunSummary(planned=len(selected), skipped_done=skipped, ran=len(todo), errors=errors,
                      wall_s=time.perf_counter() - t0, retried=retried,
                      parts_written=sink.parts_written, records_dir=out_dir)


# ----------------------------------------------------------------------------- checking

_CHECK_COLUMNS = ["run_key", "experiment", "condition", "map_id", "mission_id", "algorithm",
                  "profile", "seed", "status", "validated", "wall_time_s", "node_ceiling",
                  "nodes_resident_max", "path_length", "waypoints"]
_IDENTITY_CHECK = ("experiment", "condition", "map_id", "mission_id", "algorithm", "profile",
                   "seed")
MAX_LISTED = 10


def revalidate(manifest: Manifest, run: RunSpec, waypoints: Sequence[object]
               ) -> ValidationReport:
    """Validate stored waypoints again on the manifest's map (closed map from the closure on)."""
    fmap, poses, updates = _inputs(manifest, run)
    legs = [np.asarray(leg, dtype=np.int64).reshape(-1, 2) for leg in waypoints]
    if not updates:
        return validate_mission(fmap.grid, poses, legs)
    spans = map_versions(fmap.grid, len(poses) - 1, updates)
    return merge_reports([validate_mission(g, poses[a:b + 1], legs[a:b]) for a, b, g in spans])


def _listed(keys: Sequence[str]) -> str:
    shown = ", ".join(keys[:MAX_LISTED])
    return shown + (f" (+{len(keys) - MAX_LISTED} more)" if len(keys) > MAX_LISTED else "")


def _key_problems(expected: dict[str, RunSpec], rows: list[dict]) -> list[str]:
    counts: dict[str, list[str]] = {}
    for row in rows:
        counts.setdefault(row["run_key"], []).append(row["_part"])
    missing = [k for k in expected if k not in counts]
    dup = [f"{k} x{len(v)} ({', '.join(sorted(set(v)))})" for k, v in counts.items()
           if len(v) > 1]
    unknown = [k for k in counts if k not in expected]
    problems = []
    if missing:
        problems.append(f"missing: {len(missing)} expected run key(s) have no record: "
                        f"{_listed(missing)}")
    if dup:
        problems.append(f"duplicated: {len(dup)} run key(s) recorded more than once: "
                        f"{_listed(dup)}")
    if unknown:
        problems.append(f"unknown: {len(unknown)} recorded run key(s) are not in the manifest: "
                        f"{_listed(unknown)}")
    return problems


def _bad_time(x: float | None) -> bool:
    return x is None or not math.isfinite(x) or x < 0


def _validated_problems(manifest: Manifest, run: RunSpec, row: dict) -> list[str]:
    key, out = row["run_key"], []
    if row["status"] != STATUS_OK:
        out.append(f"record {key}: validated but status is '{row['status']}'")
    wall = row["wall_time_s"]
    if not _bad_time(wall) and wall > manifest.protocol.deadline_s:
        out.append(f"record {key}: validated but wall_time_s {wall:.3f} exceeds the deadline "
                   f"{manifest.protocol.deadline_s:g} s")
    try:
        rep = revalidate(manifest, run, row["waypoints"] or [])
    except InputError as exc:
        return [*out, f"record {key}: cannot re-validate: {exc}"]
    if not rep.valid:
        out.append(f"record {key}: validated but its stored waypoints fail re-validation "
                   f"(collision_cells={rep.collision_cells}, out_of_bounds_cells="
                   f"{rep.out_of_bounds_cells}, invalid_segments={rep.invalid_segments}, "
                   f"goal_mismatches={rep.goal_mismatches})")
    elif row["path_length"] is None or not math.isclose(rep.path_length, row["path_length"],
                                                        rel_tol=1e-6, abs_tol=1e-6):
        out.append(f"record {key}: path_length {row['path_length']} differs from its stored "
                   f"waypoints ({rep.path_length:.6f})")
    return out


def _row_problems(manifest: Manifest, run: RunSpec, row: dict) -> list[str]:
    key, out = row["run_key"], []
    bad = [f for f in _IDENTITY_CHECK if row[f] != getattr(run, f)]
    if bad:
        out.append(f"record {key}: {', '.join(bad)} do(es) not match the manifest's run")
    if row["status"] not in STATUSES:
        out.append(f"record {key}: unknown status '{row['status']}'")
    wall = row["wall_time_s"]
    if (row["status"] == STATUS_OK and _bad_time(wall)) or (wall is not None and wall < 0):
        out.append(f"record {key}: invalid wall_time_s {wall} on a '{row['status']}' row")
    ceiling, resident = row["node_ceiling"], row["nodes_resident_max"]
    if ceiling is not None and resident is not None and resident > ceiling:
        out.append(f"record {key}: ceiling violation, nodes_resident_max {resident} > "
                   f"node_ceiling {ceiling}")
    if row["validated"]:
        out.extend(_validated_problems(manifest, run, row))
    return out


def check_results(manifest: Manifest, results_dir: str | Path) -> list[str]:
    """Problems with an experiment's records (empty when complete and consistent)."""
    out_dir = records_dir(results_dir, manifest.experiment)
    expected = {r.run_key: r for r in manifest.runs}
    rows: list[dict] = []
    for path in part_files(out_dir):
        for row in read_part(path, _CHECK_COLUMNS).to_pylist():
            row["_part"] = path.name
            rows.append(row)
    problems = _key_problems(expected, rows)
    for row in rows:
        run = expected.get(row["run_key"])
        if run is not None:
            problems.extend(_row_problems(manifest, run, row))
    stale = sorted(p.name for p in out_dir.glob(".part-*.tmp")) if out_dir.is_dir() else []
    if stale:
        problems.append(f"temp files left by an interrupted writer: {_listed(stale)}")
    return problems
