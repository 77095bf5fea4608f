"""Atomic file writes: a result file is either complete or absent, never half-written.

The temp file `tempfile.mkstemp` creates is private (0600); before it is moved into place it
gets the mode a plain `open(target, "w")` would give a new file, 0o666 less the umask (0644
under the usual umask 022), so records and manifests are readable by the group and others.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path

_DEFAULT_UMASK = 0o022


def current_umask() -> int:
    """The process umask, read without changing it where the OS allows (Linux /proc)."""
    with contextlib.suppress(OSError, ValueError), open("/proc/self/status",
                                                            encoding="ascii") as fh:
        for line in fh:
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    try:  # elsewhere: set and restore (a brief, process-wide change)
        mask = os.umask(0o077)
        os.umask(mask)
        return mask
    except OSError:  # pragma: no cover
        return _DEFAULT_UMASK


def new_file_mode() -> int:
    """The permission bits a newly created file gets: 0o666 & ~umask."""
    return 0o666 & ~current_umask()


@contextlib.contextmanager
def atomic_path(target: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside `target`; move it into place only if the block succeeds
    (with the normal new-file mode, `new_file_mode`)."""
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.chmod(tmp_path, new_file_mode())
        os.replace(tmp_path, target)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


def write_atomic(target: str | os.PathLike, writer: Callable[[Path], None]) -> None:
    """Call `writer(tmp_path)` and move the result onto `target` atomically."""
    with atomic_path(target) as tmp:
        writer(tmp)


def write_text_atomic(target: str | os.PathLike, text: str) -> None:
    """Write `text` to `target` atomically (UTF-8)."""
    write_atomic(target, lambda p: p.write_text(text, encoding="utf-8"))
