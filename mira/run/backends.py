"""Fan-out backends: joblib's loky (local processes) or a Dask cluster (`mira[dask]`)."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

from mira.errors import InputError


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
