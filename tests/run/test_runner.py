"""The campaign runner on small hand-built manifests: real planners, workers and files."""

from __future__ import annotations

import io
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from mira.campaign.manifest import FrozenMap, FrozenMission, Manifest
from mira.campaign.spec import SEQUENCE_PATROL, MapSpec, Protocol, RunSpec, canonical_overrides
from mira.errors import InputError
from mira.grid.families import generate_map
from mira.grid.missions import generate_mission
from mira.records.build import strip_event_times
from mira.records.parts import part_files, read_records, write_part
from mira.records.schema import SCHEMA, content_fields, records_dir
from mira.run.campaign import run_campaign
from mira.run.one import patrol_poses, run_one
from mira.run.progress import Progress
from mira.run.results_check import check_results
from mira.run.store import exclusive

EXPERIMENT = "t-runner"
ALGORITHMS = ("astar", "prm", "mira-prm")
TESTS_DIR = Path(__file__).resolve().parent
MEMORY = "mem_growth_mb" if "mem_growth_mb" in SCHEMA.names else "peak_mem_mb"
"""The memory column (`peak_mem_mb` was renamed `mem_growth_mb`)."""


def small_manifest(seeds: int = 2, *, drop_mission: str | None = None,
                   extra_runs: tuple[RunSpec, ...] = ()) -> Manifest:
    """2 maps (rooms, random) x 2 missions x 3 algorithms x `seeds`, ceiling 60."""
    maps, missions = {}, {}
    for family, seed in (("rooms", 0), ("random", 1)):
        gm = generate_map(family, seed)
        map_id = f"{family}-{seed}"
        maps[map_id] = FrozenMap(map_id, family, gm.grid, dict(gm.closures),
                                 MapSpec(map_id, family, seed))
        for k in range(2):
            mission_id = f"{map_id}-m{k}"
            poses = generate_mission(gm.grid, "random", 4, k).poses
            missions[mission_id] = FrozenMission(mission_id, map_id, "random", 4, k, poses)
    runs = tuple(RunSpec(EXPERIMENT, "dev", m.map_id, m.mission_id, alg, "default", s, 60)
                 for m in missions.values() for alg in ALGORITHMS for s in range(seeds))
    runs += extra_runs
    if drop_mission:
        missions.pop(drop_mission)
    return Manifest(EXPERIMENT, Path("."), Protocol(), maps, missions, runs, len(runs))


def content(results: Path, experiment: str = EXPERIMENT) -> dict[str, dict]:
    """Records by key without timing and provenance fields (and event times)."""
    rows = read_records(records_dir(results, experiment)).to_pylist()
    keys = [r["run_key"] for r in rows]
    assert len(keys) == len(set(keys)), "a key recorded twice"
    out = {}
    for r in rows:
        c = {k: r[k] for k in content_fields()}
        c["events"] = strip_event_times(c["events"])
        out[r["run_key"]] = c
    return out


def keys_on_disk(results: Path, experiment: str = EXPERIMENT) -> list[str]:
    """Every run key on disk, duplicates kept."""
    return read_records(records_dir(results, experiment), ["run_key"]).column(
        "run_key").to_pylist()


@pytest.fixture(scope="module")
def manifest() -> Manifest:
    return small_manifest()


@pytest.fixture(scope="module")
def results_j1(manifest: Manifest, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("j1")
    summary = run_campaign(manifest, out, jobs=1, progress=False, batch_size=5)
    assert (summary.planned, summary.ran, summary.skipped_done) == (24, 24, 0)
    assert summary.errors == 0 and summary.parts_written == 5
    return out


def test_records_complete_and_checked(manifest: Manifest, results_j1: Path) -> None:
    recs = content(results_j1)
    assert set(recs) == {r.run_key for r in manifest.runs}
    assert check_results(manifest, results_j1) == []
    table = read_records(records_dir(results_j1, EXPERIMENT))
    assert set(table.column("algorithm").to_pylist()) == set(ALGORITHMS)
    ceilings = {r["algorithm"]: r["node_ceiling"] for r in table.to_pylist()}
    assert ceilings == {"astar": None, "prm": 60, "mira-prm": 60}  # A* is ceiling-exempt
    assert all(m is not None and m >= 0 for m in table.column(MEMORY).to_pylist())
    diagnostics = table.column("diagnostics").to_pylist()
    methods = {json.loads(d).get("peak_mem_method") for d in diagnostics}
    assert methods <= {"rss-hwm", "tracemalloc"} and len(methods) == 1
    assert sum(table.column("validated").to_pylist()) >= 12


def test_jobs_and_dask_give_the_same_records(manifest: Manifest, results_j1: Path,
                                             tmp_path: Path) -> None:
    j2 = tmp_path / "j2"
    run_campaign(manifest, j2, jobs=2, progress=False, batch_size=7)
    assert content(j2) == content(results_j1)
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        dk = tmp_path / "dask"
        summary = run_campaign(manifest, dk, backend="dask", address=cluster.scheduler_address,
                               progress=False)
    assert summary.ran == 24
    assert content(dk) == content(results_j1)
    pids = set(read_records(records_dir(dk, EXPERIMENT), ["worker_pid"]).column(
        "worker_pid").to_pylist())
    assert os.getpid() not in pids


def test_resume_skips_everything(manifest: Manifest, results_j1: Path, tmp_path: Path) -> None:
    out = tmp_path / "copy"
    shutil.copytree(results_j1, out)
    before = sorted(p.name for p in part_files(records_dir(out, EXPERIMENT)))
    summary = run_campaign(manifest, out, jobs=2, progress=False)
    assert (summary.ran, summary.skipped_done, summary.parts_written) == (0, 24, 0)
    assert sorted(p.name for p in part_files(records_dir(out, EXPERIMENT))) == before


def test_limit_and_algorithm_filter(manifest: Manifest, tmp_path: Path) -> None:
    first = run_campaign(manifest, tmp_path, jobs=1, algorithms=["prm"], limit=3,
                         progress=False)
    assert (first.planned, first.ran) == (8, 3)
    second = run_campaign(manifest, tmp_path, jobs=1, algorithms=["prm"], progress=False)
    assert (second.skipped_done, second.ran) == (3, 5)
    recs = read_records(records_dir(tmp_path, EXPERIMENT)).to_pylist()
    assert len(recs) == 8 and {r["algorithm"] for r in recs} == {"prm"}
    with pytest.raises(InputError, match="rrt"):
        run_campaign(manifest, tmp_path, algorithms=["rrt"], progress=False)


def test_second_runner_is_refused(manifest: Manifest, tmp_path: Path) -> None:
    with exclusive(tmp_path / EXPERIMENT / ".run.lock"), pytest.raises(InputError,
                                                                        match="another"):
        run_campaign(manifest, tmp_path, jobs=1, progress=False)


_KILL_SCRIPT = """
import sys
sys.path.insert(0, {tests!r})
from test_runner import small_manifest
from mira.run.campaign import run_campaign
run_campaign(small_manifest(seeds=6), {out!r}, jobs=1, batch_size=3, progress=False)
"""


def test_sigkill_then_resume(tmp_path: Path) -> None:
    manifest = small_manifest(seeds=6)
    out_dir = records_dir(tmp_path, EXPERIMENT)
    script = _KILL_SCRIPT.format(tests=str(TESTS_DIR), out=str(tmp_path))
    proc = subprocess.Popen([sys.executable, "-c", script])
    try:
        deadline = time.monotonic() + 120
        while not part_files(out_dir) and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.005)
        time.sleep(0.05)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL, "the run finished before it could be killed"
    recorded = keys_on_disk(tmp_path)
    assert 0 < len(recorded) < len(manifest.runs)
    assert len(recorded) == len(set(recorded))
    summary = run_campaign(manifest, tmp_path, jobs=2, progress=False)
    assert summary.skipped_done == len(recorded)
    assert sorted(keys_on_disk(tmp_path)) == sorted(r.run_key for r in manifest.runs)
    assert not list(out_dir.glob(".*tmp")) and not list(out_dir.glob("*.tmp"))
    assert check_results(manifest, tmp_path) == []


def test_errors_become_records_and_retry_supersedes_them(tmp_path: Path) -> None:
    bad = RunSpec(EXPERIMENT, "dev", "rooms-0", "rooms-0-m0", "prm", "default", 0, 60,
                  canonical_overrides({"k": "not-a-number"}))  # raises inside the planner
    broken = small_manifest(seeds=1, drop_mission="random-1-m1", extra_runs=(bad,))
    first = run_campaign(broken, tmp_path, jobs=2, progress=False, batch_size=4)
    assert (first.ran, first.errors) == (13, 4)
    rows = {r["run_key"]: r for r in read_records(records_dir(tmp_path, EXPERIMENT)).to_pylist()}
    err = rows[bad.run_key]
    assert err["status"] == "error" and "not-a-number" in err["failure_reason"]
    assert err["validated"] is False and err["par2_s"] == 120.0
    missing = [r for r in rows.values() if r["mission_id"] == "random-1-m1"]
    assert len(missing) == 3
    assert all(r["status"] == "error" and "mission id 'random-1-m1'" in r["failure_reason"]
               for r in missing)
    # plain resume keeps the error records; retry reruns them with the repaired manifest
    fixed = small_manifest(seeds=1, extra_runs=(bad,))
    assert run_campaign(fixed, tmp_path, jobs=1, progress=False).ran == 0
    again = run_campaign(fixed, tmp_path, jobs=1, retry_errors=True, progress=False)
    assert (again.ran, again.retried, again.errors) == (4, 4, 1)
    keys = keys_on_disk(tmp_path)
    assert sorted(keys) == sorted(r.run_key for r in fixed.runs)  # each key exactly once
    rows = {r["run_key"]: r for r in read_records(records_dir(tmp_path, EXPERIMENT)).to_pylist()}
    assert all(rows[r.run_key]["status"] != "error" for r in fixed.runs if r is not bad)
    assert rows[bad.run_key]["status"] == "error"
    assert check_results(fixed, tmp_path) == []


def _rewrite_part(path: Path, edit) -> None:
    rows = pq.read_table(path).to_pylist()
    write_part(edit(rows), path)


def test_check_results_finds_deleted_duplicated_and_tampered(
        manifest: Manifest, results_j1: Path, tmp_path: Path) -> None:
    shutil.copytree(results_j1, tmp_path, dirs_exist_ok=True)
    parts = part_files(records_dir(tmp_path, EXPERIMENT))
    rows0 = pq.read_table(parts[0]).to_pylist()
    deleted = rows0[0]["run_key"]
    _rewrite_part(parts[0], lambda rows: rows[1:])
    duplicated = pq.read_table(parts[1]).to_pylist()[0]["run_key"]
    _rewrite_part(parts[1], lambda rows: [*rows, rows[0]])
    tampered = None

    def tamper(rows):
        nonlocal tampered
        row = next(r for r in rows if r["validated"])
        tampered = row["run_key"]
        leg = row["waypoints"][0]
        leg[-1] = [leg[-1][0], leg[-1][1] + 1]  # the leg no longer ends at its target
        return rows

    _rewrite_part(parts[2], tamper)
    problems = check_results(manifest, tmp_path)
    text = "\n".join(problems)
    assert any(p.startswith("missing") and deleted in p for p in problems), text
    assert any(p.startswith("duplicated") and duplicated in p for p in problems), text
    assert any(tampered in p and "re-validation" in p for p in problems), text


def test_check_results_finds_bad_timing_and_ceiling(manifest: Manifest, results_j1: Path,
                                                    tmp_path: Path) -> None:
    shutil.copytree(results_j1, tmp_path, dirs_exist_ok=True)
    part = part_files(records_dir(tmp_path, EXPERIMENT))[0]
    rows = pq.read_table(part).to_pylist()
    ok = [r for r in rows if r["status"] == "ok" and r["node_ceiling"] is not None]
    ok[0]["wall_time_s"] = -1.0
    ok[-1]["nodes_resident_max"] = 61
    write_part(rows, part)
    text = "\n".join(check_results(manifest, tmp_path))
    assert f"record {ok[0]['run_key']}: invalid wall_time_s" in text
    assert f"record {ok[-1]['run_key']}: ceiling violation" in text


def test_patrol_run_has_48_legs(manifest: Manifest) -> None:
    grid = manifest.maps["rooms-0"].grid
    poses = generate_mission(grid, "random", 7, 3).poses
    assert len(poses) == 8 and len(patrol_poses(poses, 6)) - 1 == 48
    mission = FrozenMission("patrol", "rooms-0", "random", 7, 3, poses)
    run = RunSpec("t-patrol", "dev", "rooms-0", "patrol", "mira-prm", "default", 0, 60,
                  sequence=SEQUENCE_PATROL, epochs=6)
    m = Manifest("t-patrol", Path("."), Protocol(), manifest.maps, {"patrol": mission},
                 (run,), 48)
    rec = run_one(m, run)
    assert rec["n_legs"] == 48
    for name in ("waypoints", "leg_success", "leg_length", "leg_reference_length",
                 "leg_nodes_added", "leg_time_s", "leg_failure_reason"):
        assert len(rec[name]) == 48, name
    assert rec[MEMORY] is None  # not measured when not asked


def test_closure_run_has_one_event(tmp_path: Path) -> None:
    gm = generate_map("gate-closure", 0)
    fmap = FrozenMap("gate", "gate-closure", gm.grid, dict(gm.closures),
                     MapSpec("gate", "gate-closure"))
    poses = generate_mission(gm.grid, "random", 8, 0, keep_out=gm.keep_out).poses
    mission = FrozenMission("g0", "gate", "random", 8, 0, poses)
    runs = tuple(RunSpec("t-closure", "gate-lower", "gate", "g0", "mira-prm", profile, 0,
                         closure="gate-lower", closure_before_leg=4)
                 for profile in ("default", "full-rebuild"))
    m = Manifest("t-closure", Path("."), Protocol(), {"gate": fmap}, {"g0": mission}, runs, 16)
    run_campaign(m, tmp_path, jobs=1, progress=False)
    rows = read_records(records_dir(tmp_path, "t-closure")).to_pylist()
    assert len(rows) == 2
    for row in rows:
        events = json.loads(row["events"])
        assert len(events) == 1 and events[0]["leg"] == 4, row["failure_reason"]
        assert events[0]["event_time_s"] > 0 and "nodes_added" in events[0]
    assert check_results(m, tmp_path) == []  # legs 4.. re-validated on the closed map
    # the same waypoints through the closed gate on the open map would also be valid, but
    # a path through the closure after the event must fail: move one leg onto it
    cells = gm.closures["gate-lower"]
    part = part_files(records_dir(tmp_path, "t-closure"))[0]
    recs = pq.read_table(part).to_pylist()
    target = next(r for r in recs if r["validated"])
    leg = target["waypoints"][5]
    target["waypoints"][5] = [leg[0], [int(cells[0][0]), int(cells[0][1])], leg[-1]]
    write_part(recs, part)
    assert any(target["run_key"] in p for p in check_results(m, tmp_path))


def test_eta_waits_for_runs_measured_after_the_first_records(monkeypatch) -> None:
    """A worker's start-up (kernel compilation) before its first record is not in the rate."""
    clock = [100.0]
    monkeypatch.setattr("mira.run.progress.time.monotonic", lambda: clock[0])
    bar = Progress("mira run x", 100, stream=io.StringIO())
    clock[0] += 60.0  # compiling: nothing arrives for a minute
    bar.update([{"status": "ok"}])
    assert "ETA --:--" in bar.stats()
    clock[0] += 1.0
    bar.update([{"status": "ok"}] * 9)  # 9 runs in the second after the first record
    assert bar.stats().startswith("9.0 run/s ETA 0:10")


def test_progress_bar_on_a_tty() -> None:
    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    stream = Tty()
    bar = Progress("mira run x", 4, stream=stream)
    bar.update([{"status": "ok"}, {"status": "error"}])
    time.sleep(0.11)
    bar.update([{"status": "ok"}] * 2)
    bar.close()
    text = stream.getvalue()
    assert "\x1b[" in text and "4/4" in text and "run/s" in text and "ETA" in text
    assert "errors 1" in text and "100.0%" in text  # a rich bar, drawn a last time
    quiet = io.StringIO()
    bar = Progress("mira run x", 4, stream=quiet)
    bar.update([{"status": "ok"}] * 4)
    bar.close()
    assert "\r" not in quiet.getvalue() and quiet.getvalue().count("\n") == 1


def test_deterministic_run_one(manifest: Manifest) -> None:
    run = next(r for r in manifest.runs if r.algorithm == "mira-prm")
    a, b = run_one(manifest, run, True), run_one(manifest, run, False)
    diag_a, diag_b = json.loads(a.pop("diagnostics")), json.loads(b.pop("diagnostics"))
    assert diag_a.pop("peak_mem_method") in {"rss-hwm", "tracemalloc"}
    assert diag_a == diag_b  # memory adds its method to the diagnostics, nothing else
    assert {k: a[k] for k in content_fields() if k != "diagnostics"} == {
        k: b[k] for k in content_fields() if k != "diagnostics"}
    assert np.isfinite(a[MEMORY]) and b[MEMORY] is None


def test_dask_without_the_extra_names_it(manifest: Manifest, tmp_path: Path,
                                         monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "distributed", None)  # as if dask were not installed
    with pytest.raises(InputError, match=r"pip install 'mira\[dask\]'"):
        run_campaign(manifest, tmp_path, backend="dask", progress=False)
    assert read_records(records_dir(tmp_path, EXPERIMENT)).num_rows == 0


def test_progress_note_keeps_the_bar() -> None:
    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    stream = Tty()
    bar = Progress("mira run x", 4, stream=stream)
    bar.update([{"status": "ok"}] * 4)
    bar.note("mira run: a note")
    bar.close()
    text = stream.getvalue()
    assert "mira run: a note\n" in text
    assert "errors 0" in text.split("a note")[-1]  # the bar, drawn again below the note
    quiet = io.StringIO()
    Progress("mira run x", 4, enabled=False, stream=quiet).note("hidden")
    assert quiet.getvalue() == ""
