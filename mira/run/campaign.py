"""Run a frozen campaign: one run key at a time per process, fanned out with joblib, resumable.

Records land in the part store (`mira.run.store`), under its lock.

Resume: keys already recorded are skipped. Retry (`retry_errors`): before rerunning, the
`error` rows of the keys about to rerun are removed from their part files (each rewrite
atomic); the new rows go into new parts. At no moment does a key exist twice: a crash after
the removal leaves those keys missing, and the next resume runs them like any other.

Fan-out: joblib `Parallel(return_as="generator_unordered")` over guided chunks of runs (each
task carries only its maps and missions); records are written in parts of `batch_size` as
chunks arrive. Ctrl-C or a dead worker: what already arrived is flushed, only the chunks in
flight are lost (they rerun on resume). A SIGKILL of the runner loses the unwritten buffer;
a temp file it leaves is removed by the next run.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from mira.campaign.spec import RunSpec
from mira.errors import InputError
from mira.planners.base import STATUS_ERROR
from mira.records.schema import records_dir
from mira.run.backends import parallel_backend
from mira.run.progress import Progress
from mira.run.store import (
    BATCH_SIZE,
    PartWriter,
    drop_rows,
    exclusive,
    remove_stale_temps,
    scan_keys,
)
from mira.run.tasks import make_tasks, run_task

if TYPE_CHECKING:
    from mira.campaign.manifest import Manifest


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
