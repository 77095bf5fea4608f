"""The checkout stands on its own: no file it tracks points at a folder beside it."""

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUTSIDE = re.compile(r"\.\./\.\./shared|\.\./shared|shared/(spec|maps|seed|notes)/")
"""A path into the read-only material that sat beside the repository during development."""
TEXT = (".py", ".md", ".yaml", ".yml", ".toml", ".txt", ".cfg", ".ini", ".sh", "Makefile", "run")


def test_no_tracked_file_refers_outside_the_checkout():
    files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True,
                           check=True).stdout.split()
    this = Path(__file__).relative_to(ROOT).as_posix()
    hits = []
    for name in files:
        if name == this or not name.endswith(TEXT):
            continue
        for i, line in enumerate((ROOT / name).read_text(errors="replace").splitlines(), 1):
            if OUTSIDE.search(line):
                hits.append(f"{name}:{i}: {line.strip()}")
    assert not hits, "paths outside the checkout:\n" + "\n".join(hits)
