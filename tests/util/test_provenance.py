"""Provenance: records name the commit of the checkout the package was imported from."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from mira.util.provenance import git_state, provenance

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.skipif(shutil.which("git") is None or not (ROOT / ".git").exists(),
                    reason="not run from a git checkout")
def test_records_carry_the_commit_of_this_checkout():
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True,
                          text=True, check=True).stdout.strip()
    commit, dirty = git_state()
    assert commit == head and isinstance(dirty, bool)
    assert provenance()["git_commit"] == head


def test_a_folder_that_is_not_the_checkout_root_has_no_commit(tmp_path):
    assert git_state(ROOT / "mira") == (None, None)    # a subfolder of a repository
    assert git_state(tmp_path) == (None, None)         # not a repository at all
