"""Run a frozen campaign: one run key at a time per process, fanned out with joblib, resumable.

Records land in the part store (`mira.run.store`), under its lock.

Before anything runs, every precondition is checked and a failed one is an InputError naming
the path (exit 2): the results and records folders are folders and writable, their disk has
room for a part file, and the run lock can be taken.

Resume: keys already recorded are skipped. Retry (`retry_errors`): before rerunning, the
`error` rows of the keys about to rerun are removed from their part files (each rewrite
atomic); the new rows go into new parts. At no moment does a key exist twice: a crash after
the removal leaves those keys missing, and the next resume runs them like any other.

Fan-out: joblib `Parallel(return_as="generator_unordered", batch_size=1)` over tasks of
many runs (`mira.run.tasks`): one process round trip per chunk, not per run. Chunks are sized
as joblib pulls them (`ChunkSizer`): runs of one map, in order, until their estimated time
reaches CHUNK_TARGET_S (0.5 s; less near the end, so the workers finish together), at most
MAX_CHUNK_RUNS; a run's estimate is the median recent time of its (algorithm, profile) in the
workers, and a kind not measured yet goes alone (so the first records, the rate and the ETA
come at once). Each task carries a budget (at most CHUNK_BUDGET_S, 1 s): its worker starts no
run after it and hands back the runs it did not start, which go to the front of the queue.
So a record reaches the runner at most CHUNK_BUDGET_S plus one run (the run then going on in
its worker) after its own run finished, and the part store writes it within
FLUSH_INTERVAL_S + FLUSH_TICK_S (3.25 s) of that (`mira.run.store.PartWriter`): on disk
within about 4.25 s plus one run of being done. Workers: at most the CPUs available and the
runs pending (`mira.run.backends`). `chunk_size` fixes the runs per task instead (no budget).

Interrupts: Ctrl-C (KeyboardInterrupt) and SIGTERM (`RunTerminated`, a KeyboardInterrupt the
CLI turns into exit code 143) flush what already arrived; only runs in flight are lost (the
chunks the workers were running: they rerun on resume). A SIGKILL of the runner loses the
unwritten buffer (under 3.25 s of records, under 1000 records); its workers notice their
parent is gone and exit; a temp file it leaves is removed by the next run.

A worker that dies (a crash, the OOM killer, a kill): the pool is restarted and the runs
that were not handed out go on; the runs that were in flight (the whole chunk of each
running task, at most MAX_CHUNK_RUNS each) are rerun at the end, one at a time, each alone
in a worker: a run whose worker dies again becomes an `error` record (failure_reason names
the worker death), the others get their normal records.
"""

from __future__ import annotations

import contextlib
import os
import re
import signal
import tempfile
import threading
import time
import warnings
from collections import deque
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from mira.campaign.spec import RunSpec
from mira.errors import InputError
from mira.planners.base import STATUS_ERROR
from mira.records.parts import require_usable_results
from mira.run.backends import Pool, parallel_backend
from mira.run.one import check_plugins, failed_record
from mira.run.progress import Progress
from mira.run.store import (
    BATCH_SIZE,
    PartWriter,
    drop_rows,
    exclusive,
    lock_path,
    prepare_records_dir,
    remove_stale_temps,
    scan_keys,
)
from mira.run.tasks import ChunkSizer, TaskFactory, TaskResult, clear_contexts, run_task
from mira.warmup import CLAIMS_ENV

if TYPE_CHECKING:
    from mira.campaign.manifest import Manifest

SIGTERM_EXIT_CODE = 143
"""128 + SIGTERM: the CLI's exit code after a SIGTERM."""
MAX_DEATHS_BEFORE_ANY_RECORD = 5
"""Worker deaths before any worker returned a record, after which the runner gives up (the
workers cannot run at all: a broken environment, not a crashing run key)."""


class RunTerminated(KeyboardInterrupt):
    """SIGTERM arrived while a campaign was running (handled like Ctrl-C: what arrived is
    flushed first). The CLI exits with SIGTERM_EXIT_CODE."""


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
    workers: int = 0
    """Workers used (after the caps)."""
    worker_deaths: int = 0
    """Worker processes that died (each restarted the pool)."""
    rerun_alone: int = 0
    """Runs in flight at a worker death, rerun one at a time."""
    died: int = 0
    """Of those, runs whose worker died again: recorded as `error`."""
    notes: list[str] = field(default_factory=list)
    """The one-line notes printed while running (caps, worker deaths)."""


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


@contextlib.contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """Inside the block, SIGTERM raises RunTerminated (once; a repeated SIGTERM while the
    runner is flushing is ignored). Only in the main thread; elsewhere a no-op."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    fired = False

    def handler(signum: int, frame: Any) -> None:
        nonlocal fired
        if fired:
            return
        fired = True
        raise RunTerminated("terminated by SIGTERM")

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def worker_death(exc: BaseException) -> str | None:
    """How a worker died, when `exc` is a pool's report of a dead worker (else None)."""
    from concurrent.futures.process import BrokenProcessPool

    if type(exc).__name__ == "KilledWorker":  # distributed: the task's workers kept dying
        return "Dask worker killed while running it (KilledWorker)"
    if not isinstance(exc, BrokenProcessPool):
        return None
    codes = re.search(r"exit codes of the workers are (\{[^}]*\})", str(exc))
    return f"worker process died, exit codes {codes.group(1)}" if codes else \
        f"worker process died ({type(exc).__name__})"


class _Round:
    """The tasks of one pool pass, handed out lazily (joblib pulls them as workers free up,
    each sized by `sizer` when it is pulled); remembers which runs were handed out and which
    came back, and takes back the runs a task's budget left (`TaskResult.left`) for a later
    task."""

    def __init__(self, factory: TaskFactory, runs: Sequence[RunSpec], sizer: ChunkSizer
                 ) -> None:
        self.factory, self.sizer = factory, sizer
        self.queue: deque[RunSpec] = deque(runs)
        self.handed: dict[str, RunSpec] = {}
        self.returned: set[str] = set()
        self.closed = False
        self._lock = threading.Lock()

    def __iter__(self) -> Iterator[Any]:
        from joblib import delayed

        while True:
            with self._lock:
                if self.closed or not self.queue:
                    return
                chunk = self.sizer.take(self.queue)
                budget = self.sizer.budget_s
                self.handed.update((r.run_key, r) for r in chunk)
            yield delayed(run_task)(self.factory.task(chunk, budget))

    def settle(self, result: TaskResult) -> None:
        """A task came back: its records are in, the runs it left go back to the front."""
        with self._lock:
            keys = [r["run_key"] for r in result.records]
            self.returned.update(keys)
            timed = [(self.handed[k], s) for k, s in zip(keys, result.seconds, strict=False)
                     if k in self.handed]
            self.sizer.observe([run for run, _ in timed], [s for _, s in timed])
            for run in result.left:
                self.handed.pop(run.run_key, None)
            self.queue.extendleft(reversed(result.left))

    def rest(self) -> list[RunSpec]:
        """The runs not handed out (after the pass: those tasks left, pulled too late)."""
        with self._lock:
            return list(self.queue)

    def unfinished(self) -> tuple[list[RunSpec], list[RunSpec]]:
        """(handed out but not returned, never handed out); stops handing out."""
        with self._lock:
            self.closed = True
            lost = [r for k, r in self.handed.items() if k not in self.returned]
            return lost, list(self.queue)


@dataclass
class _Stream:
    errors: int = 0
    deaths: int = 0
    rerun_alone: int = 0
    died: int = 0
    workers: int = 0


def _parallel(pool: Pool) -> Any:
    from joblib import Parallel

    return Parallel(n_jobs=pool.n_jobs, return_as="generator_unordered", batch_size=1)


def _consume(results: Any, on_result: Any) -> None:
    """Hand each task's result to `on_result`; always close the generator (which stops
    the pool's outstanding work) without joblib's early-exit warning."""
    try:
        for result in results:
            on_result(result)
    finally:
        with warnings.catch_warnings(), contextlib.suppress(Exception):
            warnings.simplefilter("ignore")
            results.close()


def _stream(manifest: Manifest, todo: list[RunSpec], *, jobs: int, backend: str,
            address: str | None, chunk_size: int | None, measure_memory: bool,
            sink: PartWriter, bar: Progress, notes: list[str],
            plugin_dir: Path | None = None) -> _Stream:
    """Execute `todo` in parallel, writing records as they arrive."""
    out = _Stream()
    factory = TaskFactory(manifest, measure_memory, plugin_dir)
    try:
        _run_rounds(out, factory, todo, backend=backend, address=address, jobs=jobs,
                    chunk_size=chunk_size, sink=sink, bar=bar, notes=notes)
    finally:
        clear_contexts()  # what a sequential (jobs 1) campaign cached in this process
    return out


def _run_rounds(out: _Stream, factory: TaskFactory, todo: list[RunSpec], *, backend: str,
                address: str | None, jobs: int, chunk_size: int | None, sink: PartWriter,
                bar: Progress, notes: list[str]) -> None:
    """The pool passes of `_stream`, then the suspects of worker deaths, alone."""

    def note(text: str) -> None:
        notes.append(text)
        bar.note(text)

    def take(records: list[dict]) -> None:
        sink.add(records)
        bar.update(records)
        out.errors += sum(r["status"] == STATUS_ERROR for r in records)

    with parallel_backend(backend, address, jobs, len(todo)) as pool:
        out.workers = pool.workers
        if pool.note:
            note(pool.note)
        pending = sorted(todo, key=lambda r: (r.map_id, r.mission_id))
        suspects: list[RunSpec] = []
        returned_any = False
        sizer = ChunkSizer(pool.workers, fixed=chunk_size)
        while pending:
            rnd = _Round(factory, pending, sizer)

            def settle(result: TaskResult, rnd: _Round = rnd) -> None:
                rnd.settle(result)
                take(result.records)

            try:
                _consume(_parallel(pool)(rnd), settle)
                pending = rnd.rest()
            except Exception as exc:
                how = worker_death(exc)
                if how is None:
                    raise
                out.deaths += 1
                lost, pending = rnd.unfinished()
                suspects += lost
                returned_any = returned_any or bool(rnd.returned)
                note(f"mira run: a {how}; {len(lost)} run(s) in flight will be rerun alone "
                     "at the end, the other runs go on")
                if not returned_any and out.deaths >= MAX_DEATHS_BEFORE_ANY_RECORD:
                    raise InputError(
                        f"workers died {out.deaths} times before any returned a record "
                        f"(last: {how}); {len(pending) + len(suspects)} run(s) not run: "
                        "check the workers' environment, then `mira run` resumes") from None
        for run in suspects:
            out.rerun_alone += 1
            records, died = _alone(factory, pool, run)
            out.died += died
            take(records)


def _alone(factory: TaskFactory, pool: Pool, run: RunSpec) -> tuple[list[dict], bool]:
    """The record of `run` run alone in a worker, or (its worker died again) an `error`
    record naming the death; and whether it died."""
    got: list[dict] = []
    try:
        _consume(_parallel(pool)(_Round(factory, [run], ChunkSizer(fixed=1))),
                 lambda result: got.extend(result.records))
    except Exception as exc:
        how = worker_death(exc)
        if how is None:
            raise
        reason = (f"worker died while running this key: {how}; it died again when the key "
                  "was rerun alone")
        return [failed_record(factory.manifest, run, reason)], True
    return got, False


@contextlib.contextmanager
def shared_warm_up() -> Iterator[None]:
    """Workers started inside share their kernel compilation (`mira.warmup.CLAIMS_ENV`)."""
    with tempfile.TemporaryDirectory(prefix="mira-warm-up-") as claims:
        before = os.environ.get(CLAIMS_ENV)
        os.environ[CLAIMS_ENV] = claims
        try:
            yield
        finally:
            if before is None:
                os.environ.pop(CLAIMS_ENV, None)
            else:
                os.environ[CLAIMS_ENV] = before


def run_campaign(manifest: Manifest | str | Path, results_dir: str | Path, *, jobs: int = 2,
                 backend: str = "loky", address: str | None = None, limit: int | None = None,
                 algorithms: Sequence[str] | None = None, retry_errors: bool = False,
                 progress: bool = True, batch_size: int = BATCH_SIZE,
                 chunk_size: int | None = None, measure_memory: bool = True,
                 plugin_dir: str | Path | None = None) -> RunSummary:
    """Run every not-yet-recorded key of a manifest in parallel, resuming what is on disk.

    `plugin_dir`: the definition's folder, where plug-in modules are imported from and
    external planner programs run (default: the current folder); every plug-in the pending
    runs name is loaded and version-checked here first (InputError before anything runs).

    `jobs`: workers (negative: every CPU), capped at the CPUs available and the runs pending
    (a Dask cluster: at the runs pending). `chunk_size`: runs per task (default: sized by the
    runs' measured times, `ChunkSizer`).
    `measure_memory`: fill the records' memory column (`mira.run.one`: the RSS growth of the
    timed planning call, nearly free on Linux). `progress`: the bar on stderr
    (`mira.run.progress`)."""
    t0 = time.perf_counter()
    manifest = _as_manifest(manifest)
    require_usable_results(results_dir, manifest.experiment)  # names bad parts, `mira repair`
    if jobs == 0:
        raise InputError("--jobs 0: must be at least 1")
    selected = select_runs(manifest, algorithms)
    out_dir = prepare_records_dir(results_dir, manifest.experiment)
    notes: list[str] = []
    with exclusive(lock_path(results_dir, manifest.experiment)):
        remove_stale_temps(out_dir)
        on_disk = scan_keys(out_dir)
        todo, supersede = _pending(selected, on_disk, retry_errors, limit)
        retried = drop_rows(out_dir, supersede, on_disk) if supersede else 0
        sink = PartWriter(out_dir, batch_size)
        bar = Progress(f"mira run {manifest.experiment}", len(todo), progress)
        plugin_dir = Path(plugin_dir or ".").resolve()
        check_plugins(selected, plugin_dir)  # a changed plug-in fails even with nothing pending
        stream = _Stream()
        with sigterm_as_interrupt():
            try:
                if todo:
                    sink.start()
                    with shared_warm_up():
                        stream = _stream(manifest, todo, jobs=jobs, backend=backend,
                                         address=address, chunk_size=chunk_size,
                                         measure_memory=measure_memory, sink=sink, bar=bar,
                                         notes=notes, plugin_dir=plugin_dir)
            finally:
                try:
                    sink.close()
                finally:
                    bar.close()
    skipped = sum(1 for r in selected if r.run_key in on_disk and r.run_key not in supersede)
    return RunSummary(planned=len(selected), skipped_done=skipped, ran=len(todo),
                      errors=stream.errors, wall_s=time.perf_counter() - t0, retried=retried,
                      parts_written=sink.parts_written, records_dir=out_dir,
                      workers=stream.workers, worker_deaths=stream.deaths,
                      rerun_alone=stream.rerun_alone, died=stream.died, notes=notes)
