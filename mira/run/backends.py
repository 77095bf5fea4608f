"""Fan-out backends: joblib's loky (local processes) or a Dask cluster (`mira[dask]`).

Worker counts are bounded by design: loky never starts more workers than the CPUs this
process may use (`available_cpus`) or the runs pending; a Dask cluster keeps the number asked
for (its CPUs are elsewhere) but never more than the runs pending. Loky workers start a
watchdog (`mira.run.tasks.worker_init`) that ends them when the runner dies.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from dataclasses import dataclass

from mira.campaign.bounds import check_option
from mira.errors import InputError
from mira.run.tasks import worker_init


def available_cpus() -> int:
    """CPUs this process may run on (its affinity mask where the OS has one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


@dataclass(frozen=True)
class Pool:
    """What `parallel_backend` set up."""

    n_jobs: int
    """For joblib's Parallel (1: sequential, in this process)."""
    workers: int
    """Workers that run tasks at the same time."""
    note: str | None = None
    """One line when the asked-for number was capped."""


def local_workers(jobs: int, pending: int, cpus: int | None = None) -> tuple[int, str | None]:
    """Workers for a local pool: `jobs` (within its declared range, `campaign.bounds`) capped
    at the CPUs available and the runs pending; with the line that says so when capped."""
    cpus = available_cpus() if cpus is None else cpus
    want = check_option("--jobs", jobs)
    n = max(1, min(want, cpus, pending))
    if n >= want:
        return n, None
    why = []
    if n == cpus:
        why.append(f"CPUs available: {cpus}")
    if n == max(1, pending):
        why.append(f"runs pending: {pending}")
    return n, f"mira run: --jobs {jobs} capped at {n} ({', '.join(why)})"


def cluster_workers(jobs: int, pending: int) -> tuple[int, str | None]:
    """Workers of a Dask cluster started here: `jobs` as asked, at most the runs pending."""
    want = check_option("--jobs", jobs)
    n = max(1, min(want, pending))
    note = f"mira run: --jobs {jobs} capped at {n} (runs pending: {pending})" if n < want else None
    return n, note


@contextlib.contextmanager
def parallel_backend(backend: str, address: str | None, jobs: int, pending: int | None = None
                     ) -> Iterator[Pool]:
    """Configure joblib's backend for `pending` runs (None: no cap by runs)."""
    from joblib import parallel_config

    pending = 2**31 if pending is None else max(1, int(pending))
    if backend != "dask":
        n, note = local_workers(jobs, pending)
        params = ({"initializer": worker_init, "initargs": (os.getpid(),)}
                  if backend == "loky" else {})
        with parallel_config(backend=backend, **params):
            yield Pool(n, n, note)
        return
    try:
        import distributed
    except ImportError:
        raise InputError("--backend dask needs the dask extra: pip install 'mira[dask]'") from None
    with contextlib.ExitStack() as stack:
        note = None
        if address:
            client = stack.enter_context(distributed.Client(address))
        else:
            n, note = cluster_workers(jobs, pending)
            client = stack.enter_context(distributed.Client(
                n_workers=n, threads_per_worker=1, processes=True))
        workers = max(1, min(pending, sum(client.nthreads().values())))
        with parallel_config(backend="dask"):
            yield Pool(-1, workers, note)
