"""The on-disk part store of an experiment's records, and the lock that guards it.

On disk, `<results_dir>/<experiment>/records/part-<n>.parquet` hold one row per run key
(`mira.records.schema.SCHEMA`). Each part is written atomically (temp file, then rename), so a
part is complete or absent. A lock file (`<experiment>/.run.lock`, `flock`, released by the
kernel when the process dies) keeps two runners off the same directory. A temp file a killed
writer leaves behind is removed by the next run, under the lock.
"""

from __future__ import annotations

import contextlib
import re
import time
from collections.abc import Iterable, Iterator
from pathlib import Path

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from mira.errors import InputError
from mira.records.io import part_files, write_part
from mira.util.atomic import write_atomic

try:  # POSIX advisory locks; elsewhere the runner works without the guard
    import fcntl
except ImportError:  # pragma: no cover
    fcntl = None  # type: ignore[assignment]

BATCH_SIZE = 200
"""Records per part file (a part is also written every FLUSH_INTERVAL_S)."""
FLUSH_INTERVAL_S = 30.0
_PART_RE = re.compile(r"^part-(\d+)\.parquet$")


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
