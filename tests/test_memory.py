"""Peak memory of every run: the RSS probe around the timed planning call (Linux) and its
`tracemalloc` fallback, on a real campaign and on hand-built runs."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from _cli import run

from mira.campaign.manifest import FrozenMap, FrozenMission, Manifest
from mira.campaign.spec import MapSpec, Protocol, RunSpec
from mira.grid.families import generate_map
from mira.grid.missions import generate_mission
from mira.records.io import read_records
from mira.records.schema import records_dir
from mira.run import one
from mira.run.one import MEMORY_METHOD_KEY, METHOD_RSS, METHOD_TRACEMALLOC, run_one

REPO = Path(__file__).resolve().parents[1]
METHODS = {METHOD_RSS, METHOD_TRACEMALLOC}


def _rss_probe_works() -> bool:
    return os.path.exists(one.CLEAR_REFS) and os.access(one.CLEAR_REFS, os.W_OK)


def _method(record: dict) -> str | None:
    return json.loads(record["diagnostics"]).get(MEMORY_METHOD_KEY)


def one_run(height: int, width: int, algorithm: str = "astar", ceiling: int = 60
            ) -> tuple[Manifest, RunSpec]:
    """A one-key manifest: a random map of the given size, a 6-target mission."""
    gm = generate_map("random", 1, height, width)
    fmap = FrozenMap("m", "random", gm.grid, dict(gm.closures), MapSpec("m", "random", 1))
    poses = generate_mission(gm.grid, "random", 6, 0).poses
    mission = FrozenMission("mi", "m", "random", 6, 0, poses)
    exp = f"t-mem-{height}x{width}"
    spec = RunSpec(exp, "dev", "m", "mi", algorithm, "default", 0, ceiling)
    return Manifest(exp, Path("."), Protocol(), {"m": fmap}, {"mi": mission}, (spec,), 1), spec


def test_smoke_campaign_records_carry_memory(capsys, tmp_path: Path) -> None:
    exp = tmp_path / "experiments"
    shutil.copytree(REPO / "experiments", exp)
    results = tmp_path / "results"
    code, out, _ = run(["run", "smoke", "--experiments-dir", exp, "--manifests-dir",
                        tmp_path / "manifests", "--results-dir", results], capsys)
    assert code == 0 and "64 runs done" in out
    rows = read_records(records_dir(results, "smoke")).to_pylist()
    assert len(rows) == 64
    peaks = [r["peak_mem_mb"] for r in rows]
    assert all(p is not None and 0 <= p < 300 for p in peaks), peaks
    methods = {_method(r) for r in rows}
    assert methods <= METHODS and len(methods) == 1
    if _rss_probe_works():
        assert methods == {METHOD_RSS}


@pytest.mark.parametrize("probe", ["rss", "fallback"])
def test_large_map_shows_more_memory_than_a_tiny_one(probe: str) -> None:
    """In a fresh process, as in a campaign worker: the figure is RSS growth, so memory an
    earlier run (or test) freed and the allocator reuses is not counted again. Both methods:
    the RSS probe (where /proc/self/clear_refs is writable) and the tracemalloc fallback."""
    disable = "mira.run.one.CLEAR_REFS = '/nonexistent/clear_refs'" if probe == "fallback" else ""
    script = textwrap.dedent(f"""
        import json, sys
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        import mira.run.one
        {disable}
        from test_memory import one_run
        from mira.run.one import run_one
        tiny, large = one_run(48, 64), one_run(1024, 1024)
        recs = [run_one(m, spec, True) for m, spec in (tiny, large)]
        print(json.dumps([[r["status"], r["peak_mem_mb"], json.loads(r["diagnostics"])
                           .get("peak_mem_method")] for r in recs]))
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         check=True, cwd=REPO).stdout.strip().splitlines()[-1]
    (status_a, small, method_a), (status_b, big, method_b) = json.loads(out)
    assert status_a == status_b == "ok"
    expected = METHOD_RSS if probe == "rss" and _rss_probe_works() else METHOD_TRACEMALLOC
    assert method_a == method_b == expected
    # A* on a 1024x1024 map holds per-cell arrays of several MiB; on 48x64 a few KiB
    assert big > 4 and big > 10 * max(small, 0.1), (small, big)


@pytest.mark.parametrize("where", ["missing", "directory"])
def test_tracemalloc_fallback_without_clear_refs(monkeypatch: pytest.MonkeyPatch,
                                                 tmp_path: Path, where: str) -> None:
    path = tmp_path / "clear_refs"
    if where == "directory":
        path.mkdir()  # opening it for writing fails, as an unwritable clear_refs would
    monkeypatch.setattr(one, "CLEAR_REFS", str(path))
    assert one.reset_peak_rss() is None
    manifest, spec = one_run(96, 128, "prm", 120)
    rec = run_one(manifest, spec, True)
    assert rec["status"] == "ok" and _method(rec) == METHOD_TRACEMALLOC
    assert rec["peak_mem_mb"] is not None and 0 < rec["peak_mem_mb"] < 300
    off = run_one(manifest, spec, False)
    assert off["peak_mem_mb"] is None and _method(off) is None


@pytest.mark.skipif(not _rss_probe_works(), reason="needs a writable /proc/self/clear_refs")
def test_rss_probe_counts_numpy_allocations() -> None:
    import numpy as np

    before = one.reset_peak_rss()
    assert before is not None
    block = np.ones(64 * 2**20 // 8)  # 64 MiB, touched
    grown = one.rss_growth_mb(before)
    del block
    assert grown is not None and 60 < grown < 200
