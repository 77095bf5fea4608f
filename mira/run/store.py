"""The on-disk part store of an experiment's records, and the lock that guards it.

On disk, `<results_dir>/<experiment>/records/part-<n>.parquet` hold one row per run key
(`mira.records.schema.SCHEMA`). Each part is written atomically (temp file, then rename), so a
part is complete or absent. A lock file (`<experiment>/.run.lock`, `flock`, released by the
kernel when the process dies) keeps two runners off the same directory. A temp file a killed
writer leaves behind is removed by the next run, under the lock.

`prepare_records_dir` checks, before anything runs, that the folders are folders, that the
records folder takes a file and that its disk has room for a part (`MIN_FREE_BYTES`).

`PartWriter` bounds what a SIGKILL of the runner can lose: a part is written as soon as
`BATCH_SIZE` records are buffered, and a background thread writes the buffer once its oldest
record has waited `FLUSH_INTERVAL_S`, so no record that reached the runner stays unwritten
longer than about `FLUSH_INTERVAL_S + FLUSH_TICK_S` (3.25 s) and never more than
`BATCH_SIZE - 1` records are in memory. Parts are large (a campaign writes a part every few
seconds, not every 50 records): fewer files to write, list and read back.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import tempfile
import threading
import time
from collections.abc import Iterable, Iterator
from pathlib import Path

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from mira.errors import InputError
from mira.records.parts import PART_WRITE_OPTIONS, part_files, write_part
from mira.records.schema import records_dir
from mira.util.atomic import write_atomic

try:  # POSIX advisory locks; elsewhere the runner works without the guard
    import fcntl
except ImportError:  # pragma: no cover
    fcntl = None  # type: ignore[assignment]

BATCH_SIZE = 1000
"""Records per part file at most (a part is also written once the oldest buffered record has
waited FLUSH_INTERVAL_S: at Exp.3's rate a part holds a few hundred records)."""
FLUSH_INTERVAL_S = 3.0
FLUSH_TICK_S = 0.25
"""How often the background thread looks at the buffer's age."""
MIN_FREE_BYTES = 8 * 2**20
"""Free disk space `mira run` needs before it starts (a part of 1000 records is about 2 MB)."""
LOCK_NAME = ".run.lock"
_PART_RE = re.compile(r"^part-(\d+)\.parquet$")


def _why(exc: OSError) -> str:
    return exc.strerror or type(exc).__name__


def lock_path(results_dir: str | Path, experiment: str) -> Path:
    """`<results_dir>/<experiment>/.run.lock`."""
    return Path(results_dir) / experiment / LOCK_NAME


def check_results_folder(results_dir: str | Path) -> None:
    """InputError when `--results-dir` is a file or cannot be created where it is asked for."""
    path = Path(results_dir)
    if path.exists() and not path.is_dir():
        raise InputError(f"--results-dir {path}: is a file, not a folder")
    ancestor = path
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise InputError(f"--results-dir {path}: {ancestor} is a file, not a folder")


def _folder(path: Path, what: str) -> None:
    if path.exists() and not path.is_dir():
        raise InputError(f"{path}: the {what} is a file, not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"{path}: cannot create the {what} ({_why(exc)})") from None


def _probe_write(folder: Path) -> None:
    """Create and delete a temp file in `folder` (named like a part temp file, so a probe a
    killed runner leaves is removed with the other stale temps)."""
    fd, name = tempfile.mkstemp(prefix=".part-probe-", suffix=".tmp", dir=folder)
    os.close(fd)
    os.unlink(name)


def free_bytes(folder: Path) -> int:
    """Free bytes on the disk holding `folder`."""
    return shutil.disk_usage(folder).free


def prepare_records_dir(results_dir: str | Path, experiment: str) -> Path:
    """Create `<results_dir>/<experiment>/records` and check it can take part files: each
    folder a folder, the records folder writable, at least MIN_FREE_BYTES free on its disk.
    InputError naming the path otherwise. Returns the records folder."""
    check_results_folder(results_dir)
    results = Path(results_dir)
    out_dir = records_dir(results, experiment)
    _folder(results, "results folder")
    _folder(out_dir.parent, f"results folder of {experiment}")
    _folder(out_dir, f"records folder of {experiment}")
    for folder in (out_dir.parent, out_dir):
        try:
            _probe_write(folder)
        except OSError as exc:
            raise InputError(f"{folder}: cannot write there ({_why(exc)})") from None
    free = free_bytes(out_dir)
    if free < MIN_FREE_BYTES:
        raise InputError(f"{out_dir}: only {free / 2**20:.1f} MB free on its disk; `mira run` "
                         f"needs at least {MIN_FREE_BYTES / 2**20:.0f} MB to write record parts")
    return out_dir


@contextlib.contextmanager
def exclusive(lock_path: Path) -> Iterator[None]:
    """Hold the experiment's run lock; InputError when another runner holds it, or when the
    lock cannot be a lock file (a folder of that name, no permission)."""
    lock_path = Path(lock_path)
    if lock_path.is_dir():
        raise InputError(f"{lock_path}: is a folder, not the run lock file; remove it")
    try:
        lock_path.parent.mkdir(parents=True, exist_ok=True)
        fh = open(lock_path, "a+")  # noqa: SIM115 - held for the whole block
    except OSError as exc:
        raise InputError(f"{lock_path}: cannot open the run lock ({_why(exc)})") from None
    with fh:
        if fcntl is not None:
            try:
                fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                fh.seek(0)
                holder = fh.read(32).strip()
                who = f" (pid {holder})" if holder.isdigit() else ""
                raise InputError(f"{lock_path}: another `mira run`{who} is writing these "
                                 "results; wait for it to finish") from None
            except OSError as exc:
                raise InputError(f"{lock_path}: cannot take the run lock ({_why(exc)})") from None
            with contextlib.suppress(OSError):
                fh.seek(0)
                fh.truncate()
                fh.write(f"{os.getpid()}\n")
                fh.flush()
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
            write_atomic(path, lambda tmp, t=kept: pq.write_table(t, tmp, **PART_WRITE_OPTIONS))
    return removed


SUPERSEDED_DIR = "superseded"
"""`results/EXP/superseded/`: records of run keys the current manifest no longer has."""


def supersede_rows(out_dir: Path, known: set[str]) -> tuple[int, Path | None]:
    """Move the rows whose run key is not in `known` (an older manifest's, e.g. a plug-in's
    previous version) into one part file under results/EXP/superseded/; the file is written
    before the rows are removed, so a crash can leave a copy but never lose one. Returns
    (rows moved, the file or None)."""
    on_disk = scan_keys(out_dir)
    unknown = {k for k in on_disk if k not in known}
    if not unknown:
        return 0, None
    value_set = pa.array(sorted(unknown))
    paths = sorted({p for k in unknown for p, _ in on_disk[k]})
    parts = [pq.read_table(p) for p in paths]
    table = pa.concat_tables([t.filter(pc.is_in(t.column("run_key"), value_set=value_set))
                              for t in parts], promote_options="default")
    dest_dir = out_dir.parent / SUPERSEDED_DIR
    dest_dir.mkdir(exist_ok=True)
    taken = [int(m.group(1)) for p in dest_dir.iterdir() if (m := _PART_RE.match(p.name))]
    dest = dest_dir / f"part-{max(taken, default=0) + 1:06d}.parquet"
    write_atomic(dest, lambda tmp: pq.write_table(table, tmp, **PART_WRITE_OPTIONS))
    drop_rows(out_dir, unknown, on_disk)
    return table.num_rows, dest


class PartWriter:
    """Buffers records and writes them as numbered part files, atomically.

    A part is written when `batch_size` records are buffered, and (`start()`: by a background
    thread, else at the next `add`) once the oldest buffered record has waited `interval_s`.
    Interrupt-safe: an exception (Ctrl-C, SIGTERM) raised while a part is being written
    leaves each record either in a part on disk or still in the buffer, never both.
    """

    def __init__(self, out_dir: Path, batch_size: int = BATCH_SIZE,
                 interval_s: float = FLUSH_INTERVAL_S) -> None:
        """Start numbering after the highest existing part."""
        self.out_dir = out_dir
        self.batch_size = max(1, int(batch_size))
        self.interval_s = interval_s
        numbers = [int(m.group(1)) for p in part_files(out_dir)
                   if (m := _PART_RE.match(p.name))]
        self.next_index = max(numbers, default=0) + 1
        self._items: list[tuple[float, dict]] = []
        """(arrival time, record) of each buffered record, oldest first."""
        self.parts_written = 0
        self.records_written = 0
        self.last_flush = time.monotonic()
        self._lock = threading.RLock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._failure: InputError | None = None

    def start(self, tick_s: float = FLUSH_TICK_S) -> PartWriter:
        """Start the background thread that writes a buffer older than `interval_s`."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._tick, args=(tick_s,),
                                            name="mira-part-writer", daemon=True)
            self._thread.start()
        return self

    def close(self) -> None:
        """Stop the background thread and write whatever is buffered."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join()
        self.flush()

    def _tick(self, tick_s: float) -> None:
        while not self._stop.wait(tick_s):
            with self._lock:
                if self._failure is None and self._due():
                    try:
                        self._write(len(self._items))
                    except InputError as exc:
                        self._failure = exc

    @property
    def buffer(self) -> list[dict]:
        """The records not written yet."""
        return [rec for _, rec in self._items]

    def _due(self) -> bool:
        items = self._items
        return bool(items) and time.monotonic() - items[0][0] >= self.interval_s

    def _raise_failure(self) -> None:
        if self._failure is not None:
            exc, self._failure = self._failure, None
            raise exc

    def add(self, records: Iterable[dict]) -> None:
        """Buffer records; write a part when the batch is full or the oldest record is due."""
        now = time.monotonic()
        items = [(now, rec) for rec in records]
        with self._lock:
            self._raise_failure()
            self._items = self._items + items
            while len(self._items) >= self.batch_size:
                self._write(self.batch_size)
            if self._due():
                self._write(len(self._items))

    def flush(self) -> None:
        """Write whatever is buffered as the next part file."""
        with self._lock:
            self._raise_failure()
            if self._items:
                self._write(len(self._items))

    def _write(self, n: int) -> None:
        path = self.out_dir / f"part-{self.next_index:06d}.parquet"
        items = self._items
        self._items = items[n:]  # one store: an interrupt sees the old or the new list
        written = False
        try:
            write_part([rec for _, rec in items[:n]], path)
            written = True
        except OSError as exc:
            raise InputError(f"{path}: cannot write a record part ({_why(exc)}); "
                             f"{len(items)} record(s) not written, their keys rerun on the "
                             "next `mira run`") from None
        finally:
            if written or path.exists():  # on disk (even if interrupted after the rename)
                self.next_index += 1
                self.parts_written += 1
                self.records_written += n
                self.last_flush = time.monotonic()
            else:  # not on disk: keep the records buffered
                self._items = items[:n] + self._items
