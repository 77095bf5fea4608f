"""Where a record came from: package version, git state, interpreter, host and process.

Computed once per process (git is asked at most once, read-only, with a timeout); the runner
adds each record's own `started_at`.
"""

from __future__ import annotations

import os
import platform
import socket
import subprocess
from pathlib import Path

import numpy as np

GIT_TIMEOUT_S = 5.0
_cache: dict[int, dict] = {}


def package_version() -> str:
    """The installed `mira` distribution version ('unknown' when not installed)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("mira")
    except PackageNotFoundError:
        return "unknown"


def _git(root: Path, *args: str) -> str | None:
    """Output of a read-only git command in `root`, or None when git fails or is absent."""
    try:
        out = subprocess.run(["git", "--no-optional-locks", "-C", str(root), *args],
                             capture_output=True, text=True, timeout=GIT_TIMEOUT_S, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout if out.returncode == 0 else None


def git_state(root: Path | None = None) -> tuple[str | None, bool | None]:
    """(commit, dirty) of the checkout holding the package; (None, None) when not a checkout.

    Dirty means tracked files differ from the commit (untracked files are ignored). A git
    repository that merely contains an installed copy (a venv inside some repo) does not count.
    """
    root = (root or Path(__file__).resolve().parents[2]).resolve()  # mira/util/ -> checkout
    top = _git(root, "rev-parse", "--show-toplevel")
    if top is None or Path(top.strip()).resolve() != root:
        return None, None
    commit = _git(root, "rev-parse", "HEAD")
    status = _git(root, "status", "--porcelain", "--untracked-files=no")
    return (commit.strip() if commit else None,
            None if status is None else bool(status.strip()))


def provenance() -> dict:
    """Provenance fields of this process (cached per pid; a copy, safe to modify)."""
    pid = os.getpid()
    if pid not in _cache:
        commit, dirty = git_state()
        _cache[pid] = {
            "mira_version": package_version(),
            "git_commit": commit,
            "git_dirty": dirty,
            "python_version": platform.python_version(),
            "numpy_version": np.__version__,
            "host": socket.gethostname(),
            "worker_pid": pid,
        }
    return dict(_cache[pid])
