"""Memory of every run: the memory growth (`mem_growth_mb`: the RSS probe around the timed
planning call on Linux, its `tracemalloc` fallback) and the bytes the result holds
(`held_bytes`), on a real campaign, on hand-built runs and on a plug-in planner that
allocates known amounts (tests/_alloc_planner.py)."""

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
from mira.planners import registry
from mira.records.parts import read_records
from mira.records.schema import HELD_BYTES, MEM_GROWTH, records_dir
from mira.run import one
from mira.run.one import MEMORY_METHOD_KEY, METHOD_RSS, METHOD_TRACEMALLOC, run_one

REPO = Path(__file__).resolve().parents[2]
TESTS = Path(__file__).resolve().parents[1]
HERE = Path(__file__).resolve().parent
METHODS = {METHOD_RSS, METHOD_TRACEMALLOC}
MIB = 2**20
ROADMAP_PLANNERS = {"mira-prm", "prm", "prm-star", "le-hg-prm"}
"""The smoke campaign's planners: each returns its final roadmap, so each record holds bytes."""


def _rss_probe_works() -> bool:
    return os.path.exists(one.CLEAR_REFS) and os.access(one.CLEAR_REFS, os.W_OK)


def _method(record: dict) -> str | None:
    return json.loads(record["diagnostics"]).get(MEMORY_METHOD_KEY)


def one_run(height: int, width: int, algorithm: str = "astar", ceiling: int = 60,
            profile: str = "default", plugin: str | None = None) -> tuple[Manifest, RunSpec]:
    """A one-key manifest: a random map of the given size, a 6-target mission."""
    gm = generate_map("random", 1, height, width)
    fmap = FrozenMap("m", "random", gm.grid, dict(gm.closures), MapSpec("m", "random", 1))
    poses = generate_mission(gm.grid, "random", 6, 0).poses
    mission = FrozenMission("mi", "m", "random", 6, 0, poses)
    exp = f"t-mem-{height}x{width}"
    spec = RunSpec(exp, "dev", "m", "mi", algorithm, profile, 0, ceiling, plugin=plugin)
    return Manifest(exp, Path("."), Protocol(), {"m": fmap}, {"mi": mission}, (spec,), 1), spec


def alloc_run(profile: str = "default") -> tuple[Manifest, RunSpec]:
    """A one-key manifest running the known-allocation plug-in (tests/_alloc_planner.py)."""
    spec = registry.register_plugin("alloc", entry="_alloc_planner:AllocPlanner",
                                    base_dir=TESTS)
    return one_run(48, 64, "alloc", None, profile, spec.plugin.token)


def test_smoke_campaign_records_carry_memory(capsys, tmp_path: Path) -> None:
    exp = tmp_path / "experiments"
    shutil.copytree(REPO / "experiments", exp)
    results = tmp_path / "results"
    code, out, _ = run(["run", "smoke", "--experiments-dir", exp, "--manifests-dir",
                        tmp_path / "manifests", "--results-dir", results], capsys)
    assert code == 0 and "64 runs done" in out
    rows = read_records(records_dir(results, "smoke")).to_pylist()
    assert len(rows) == 64
    growth = [r[MEM_GROWTH] for r in rows]
    assert all(g is not None and 0 <= g < 300 for g in growth), growth
    methods = {_method(r) for r in rows}
    assert methods <= METHODS and len(methods) == 1
    if _rss_probe_works():
        assert methods == {METHOD_RSS}
    assert {r["algorithm"] for r in rows} == ROADMAP_PLANNERS
    held = [r[HELD_BYTES] for r in rows]
    assert all(h is not None and 0 < h < 64 * MIB for h in held), held  # the final roadmap


@pytest.mark.parametrize("probe", ["rss", "fallback"])
def test_large_map_shows_more_memory_than_a_tiny_one(probe: str) -> None:
    """In a fresh process, as in a campaign worker: the figure is memory growth, so memory an
    earlier run (or test) freed and the allocator reuses is not counted again. Both methods:
    the RSS probe (where /proc/self/clear_refs is writable) and the tracemalloc fallback."""
    disable = "mira.run.one.CLEAR_REFS = '/nonexistent/clear_refs'" if probe == "fallback" else ""
    script = textwrap.dedent(f"""
        import json, sys
        sys.path[:0] = [{str(HERE)!r}, {str(TESTS)!r}]
        import mira.run.one
        {disable}
        from test_memory import one_run
        from mira.run.one import run_one
        tiny, large = one_run(48, 64), one_run(1024, 1024)
        recs = [run_one(m, spec, True) for m, spec in (tiny, large)]
        print(json.dumps([[r["status"], r["mem_growth_mb"], json.loads(r["diagnostics"])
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
    assert rec[MEM_GROWTH] is not None and 0 < rec[MEM_GROWTH] < 300
    off = run_one(manifest, spec, False)
    assert off[MEM_GROWTH] is None and _method(off) is None


@pytest.mark.skipif(not _rss_probe_works(), reason="needs a writable /proc/self/clear_refs")
def test_rss_probe_counts_numpy_allocations() -> None:
    import numpy as np

    before = one.reset_peak_rss()
    assert before is not None
    block = np.ones(64 * 2**20 // 8)  # 64 MiB, touched
    grown = one.rss_growth_mb(before)
    del block
    assert grown is not None and 60 < grown < 200


def test_held_bytes_of_a_planner_that_keeps_a_known_amount() -> None:
    """The plug-in's result keeps exactly 3 MiB of float64 ones, plus a view of them, two
    more references, the map and the map's prepared free-cell index: held_bytes is 3 MiB to
    the byte (nbytes is exact, so no tolerance; the view and the references are the same
    buffer, the map and the prepared index are not the run's own). Measured with memory on
    or off alike (it is a content field)."""
    manifest, spec = alloc_run()
    on, off = run_one(manifest, spec, True), run_one(manifest, spec, False)
    assert on["status"] == off["status"] == "failed"  # its legs fail: no waypoints held
    assert on[HELD_BYTES] == off[HELD_BYTES] == 3 * MIB
    small, small_spec = alloc_run("small")
    assert run_one(small, small_spec)[HELD_BYTES] == MIB


@pytest.mark.parametrize("probe", ["rss", "fallback"])
def test_memory_growth_of_a_planner_that_allocates_a_known_amount(probe: str) -> None:
    """In a fresh process the plug-in touches 48 MiB during the call and frees it before it
    keeps 3 MiB: the growth is its 48 MiB peak (measured: 47.75 MiB by RSS, 48.00 by
    tracemalloc). Tolerance: -1 MiB for page rounding and memory the process releases during
    the call before the peak (the RSS baseline is taken before it), +8 MiB for the
    interpreter's and allocator's own allocations during the call and the kept 3 MiB should
    the allocator place it beside the peak."""
    disable = "mira.run.one.CLEAR_REFS = '/nonexistent/clear_refs'" if probe == "fallback" else ""
    script = textwrap.dedent(f"""
        import json, sys
        sys.path[:0] = [{str(HERE)!r}, {str(TESTS)!r}]
        import mira.run.one
        {disable}
        from test_memory import alloc_run
        from mira.run.one import run_one
        rec = run_one(*alloc_run(), True)
        print(json.dumps([rec["mem_growth_mb"], json.loads(rec["diagnostics"])
                          .get("peak_mem_method")]))
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         check=True, cwd=REPO).stdout.strip().splitlines()[-1]
    growth, method = json.loads(out)
    expected = METHOD_RSS if probe == "rss" and _rss_probe_works() else METHOD_TRACEMALLOC
    assert method == expected
    assert 47 <= growth <= 48 + 3 + 8, growth
