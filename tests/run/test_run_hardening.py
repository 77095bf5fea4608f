"""`mira run` under attack: absurd worker counts and limits, broken results folders, signals,
a killed runner and a dying worker. Each test starts from the reproduction that failed."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from _cli import run

import mira.run.campaign as campaign_mod
import mira.run.store as store
from mira.campaign.manifest import load_manifest
from mira.errors import InputError
from mira.records.parts import part_files, read_records
from mira.records.schema import records_dir
from mira.run.backends import available_cpus, cluster_workers, local_workers
from mira.run.campaign import run_campaign
from mira.run.one import failed_record
from mira.run.store import (
    BATCH_SIZE,
    FLUSH_INTERVAL_S,
    FLUSH_TICK_S,
    PartWriter,
    exclusive,
)
from mira.run.tasks import CHUNK_BUDGET_S, RUN_DELAY_ENV, WORKER_EXIT_ENV, make_tasks

REPO = Path(__file__).resolve().parents[2]
OPTS = ["--experiments-dir", REPO / "experiments", "--manifests-dir", REPO / "manifests"]
SMOKE_RUNS = 64


@pytest.fixture(scope="module")
def smoke():
    return load_manifest(REPO / "manifests" / "smoke")


def _keys(results: Path) -> list[str]:
    return read_records(records_dir(results, "smoke"), ["run_key"]).column("run_key").to_pylist()


# ---- processes: psutil when installed, else /proc ----------------------------------------

def _proc_children(pid: int) -> set[int]:
    """Every live descendant of `pid`, from the ppid field of /proc/*/stat."""
    parent_of = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            parent_of[int(d.name)] = int(stat[stat.rindex(")") + 2:].split()[1])
    found, frontier = set(), {pid}
    while frontier:
        frontier = {c for c, p in parent_of.items() if p in frontier} - found
        found |= frontier
    return found


def children(pid: int) -> set[int]:
    try:
        import psutil
    except ImportError:
        return _proc_children(pid)
    try:
        return {c.pid for c in psutil.Process(pid).children(recursive=True)}
    except psutil.NoSuchProcess:
        return set()


def alive(pid: int) -> bool:
    """Running (a zombie waiting to be reaped counts as dead)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat[stat.rindex(")") + 2] != "Z"


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def start_run(results: Path, delay_s: float, *extra: str) -> subprocess.Popen:
    env = dict(os.environ, **{RUN_DELAY_ENV: str(delay_s)})
    env.pop(WORKER_EXIT_ENV, None)
    cmd = [sys.executable, "-m", "mira.cli.app", "run", "smoke", "--jobs", "2", "--no-memory",
           *map(str, OPTS), "--results-dir", str(results), *extra]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env, cwd=results.parent)


def wait_for_workers(proc: subprocess.Popen, n: int = 2, timeout: float = 60) -> set[int]:
    """The runner's children once `n` loky workers are among them."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        kids = children(proc.pid)
        if sum("loky" in _cmdline(k) and "resource_tracker" not in _cmdline(k)
               for k in kids) >= n:
            return kids
        time.sleep(0.05)
    raise AssertionError(f"no {n} workers appeared (exit {proc.poll()})")


def wait_dead(pids: set[int], timeout: float = 10) -> set[int]:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        left = {p for p in pids if alive(p)}
        if not left:
            return left
        time.sleep(0.1)
    return {p for p in pids if alive(p)}


# ---- 1, 5: worker counts and limits ------------------------------------------------------

def test_jobs_1000_limit_4_is_capped(capsys, tmp_path) -> None:
    code, out, err = run(["run", "smoke", "--jobs", "1000", "--limit", "4", "--no-memory", *OPTS,
                          "--results-dir", tmp_path], capsys)
    cap = min(available_cpus(), 4)
    assert code == 0 and "4 runs done" in out
    lines = [line for line in err.splitlines() if "capped" in line]
    assert len(lines) == 1 and lines[0].startswith(f"mira run: --jobs 1000 capped at {cap} (")
    pids = set(read_records(records_dir(tmp_path, "smoke"), ["worker_pid"]).column(
        "worker_pid").to_pylist())
    assert len(pids) <= cap


def test_worker_caps() -> None:
    assert available_cpus() == len(os.sched_getaffinity(0))
    n, note = local_workers(1000, 4, cpus=2)
    assert n == 2 and note == "mira run: --jobs 1000 capped at 2 (CPUs available: 2)"
    n, note = local_workers(8, 3, cpus=16)
    assert n == 3 and "runs pending: 3" in note
    assert local_workers(2, 100, cpus=16) == (2, None)
    assert local_workers(10**9, 10**9, cpus=2)[0] == 2
    assert cluster_workers(1000, 4)[0] == 4  # a cluster: no CPU cap, but the runs pending
    assert cluster_workers(64, 1000) == (64, None)
    for jobs in (0, -1):  # the library holds the CLI's range too: -1 is not "every CPU"
        with pytest.raises(InputError, match=rf"--jobs {jobs}: must be an integer in \[1, "):
            local_workers(jobs, 4)
        with pytest.raises(InputError, match=rf"--jobs {jobs}: must be an integer in \[1, "):
            cluster_workers(jobs, 4)


@pytest.mark.parametrize(("args", "needle"), [
    (["--jobs", "0"], "--jobs 0"), (["--jobs", "-5"], "--jobs -5"),
    (["--limit", "-1"], "--limit -1"), (["--limit", "0"], "--limit 0"),
])
def test_absurd_jobs_and_limit_are_one_error_line(capsys, tmp_path, args, needle) -> None:
    code, _, err = run(["run", "smoke", *args, *OPTS, "--results-dir", tmp_path / "r"], capsys)
    assert code == 2 and needle in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "r").exists()


def test_huge_jobs_and_limit_are_capped(capsys, tmp_path, smoke) -> None:
    code, out, err = run(["run", "smoke", "--jobs", str(10**9), "--limit", str(10**12),
                          "--algorithms", "prm", "--no-memory", *OPTS, "--results-dir", tmp_path],
                         capsys)
    assert code == 0 and "16 runs done" in out and "capped at" in err
    assert sorted(_keys(tmp_path)) == sorted(r.run_key for r in smoke.runs if r.algorithm == "prm")
    with pytest.raises(InputError, match="--jobs 0"):
        run_campaign(smoke, tmp_path, jobs=0, progress=False)


# ---- 2: preconditions before the first run -----------------------------------------------

def _results_is_file(tmp: Path) -> tuple[Path, str]:
    (tmp / "res").write_text("")
    return tmp / "res", "is a file"


def _records_is_file(tmp: Path) -> tuple[Path, str]:
    (tmp / "res" / "smoke").mkdir(parents=True)
    (tmp / "res" / "smoke" / "records").write_text("")
    return tmp / "res", "records"


def _lock_is_folder(tmp: Path) -> tuple[Path, str]:
    (tmp / "res" / "smoke" / ".run.lock").mkdir(parents=True)
    return tmp / "res", ".run.lock: is a folder"


def _not_writable(tmp: Path) -> tuple[Path, str]:
    return tmp / "res", "cannot write there"


def _disk_full(tmp: Path) -> tuple[Path, str]:
    return tmp / "res", "MB free"


@pytest.mark.parametrize("case", [_results_is_file, _records_is_file, _lock_is_folder,
                                  _not_writable, _disk_full])
def test_preconditions_fail_before_any_run(capsys, tmp_path, monkeypatch, case) -> None:
    results, needle = case(tmp_path)
    if case is _not_writable:  # as root, permissions cannot make a folder read-only
        def refuse(folder):
            raise PermissionError(13, "Permission denied", str(folder))
        monkeypatch.setattr(store, "_probe_write", refuse)
    if case is _disk_full:
        usage = store.shutil.disk_usage(tmp_path)
        monkeypatch.setattr(store.shutil, "disk_usage",
                            lambda p: usage._replace(free=3 * 2**20))

    def planned(*a, **k):
        raise AssertionError("runs were started before the precondition was checked")

    monkeypatch.setattr(campaign_mod, "_stream", planned)
    code, out, err = run(["run", "smoke", "--no-memory", *OPTS, "--results-dir", results], capsys)
    assert code == 2, (out, err)
    assert len(err.strip().splitlines()) == 1 and needle in err and str(results) in err
    assert not results.is_dir() or not part_files(records_dir(results, "smoke"))
    if case is _disk_full:
        assert "only 3.0 MB free" in err


def test_lock_held_by_another_run(capsys, tmp_path, monkeypatch) -> None:
    monkeypatch.setattr(campaign_mod, "_stream", lambda *a, **k: pytest.fail("planned"))
    holder = subprocess.Popen([sys.executable, "-c", (
        "import sys, time; from pathlib import Path; from mira.run.store import exclusive\n"
        f"with exclusive(Path({str(tmp_path / 'smoke' / '.run.lock')!r})):\n"
        "    print('held', flush=True); time.sleep(60)")], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        code, _, err = run(["run", "smoke", *OPTS, "--results-dir", tmp_path], capsys)
        assert code == 2 and "another `mira run`" in err and f"pid {holder.pid}" in err
        assert len(err.strip().splitlines()) == 1
    finally:
        holder.kill()
        holder.communicate()
    with exclusive(tmp_path / "smoke" / ".run.lock"):  # released with its holder's death
        pass


# ---- 4: what a SIGKILL can lose ----------------------------------------------------------

def test_flush_bounds_and_chunk_budget(smoke) -> None:
    # a record reaches the runner within a task's budget (plus the one run then going on)
    # and is on disk FLUSH_INTERVAL_S + FLUSH_TICK_S after that: under 5 s in all
    assert CHUNK_BUDGET_S + FLUSH_INTERVAL_S + FLUSH_TICK_S < 5.0
    assert BATCH_SIZE <= 1000  # what a SIGKILL of the runner can lose at most
    tasks = make_tasks(smoke, smoke.runs[:10])
    assert [len(t.runs) for t in tasks] == [1] * 10  # fixed size: 1 unless asked
    assert [len(t.runs) for t in make_tasks(smoke, smoke.runs[:10], 4)] == [4, 4, 2]
    assert len({t.context_key for t in tasks}) == len({r.map_id for r in smoke.runs[:10]})


def _records(smoke, n: int) -> list[dict]:
    return [failed_record(smoke, r, "test record") for r in smoke.runs[:n]]


def test_part_writer_writes_by_age_without_new_records(smoke, tmp_path) -> None:
    sink = PartWriter(tmp_path, batch_size=50, interval_s=0.3).start(tick_s=0.05)
    try:
        sink.add(_records(smoke, 3))
        deadline = time.monotonic() + 5
        while not part_files(tmp_path) and time.monotonic() < deadline:
            time.sleep(0.02)
        assert len(part_files(tmp_path)) == 1 and not sink.buffer  # no further add needed
        sink.add(_records(smoke, 50))
        assert len(part_files(tmp_path)) == 2  # a full batch is written at once
    finally:
        sink.close()


def test_part_writer_interrupt_keeps_each_record_once(smoke, tmp_path, monkeypatch) -> None:
    real = store.write_part

    def after_rename(records, path):
        real(records, path)
        raise KeyboardInterrupt

    def before_rename(records, path):
        raise KeyboardInterrupt

    sink = PartWriter(tmp_path, batch_size=1000)
    sink.add(_records(smoke, 4))
    monkeypatch.setattr(store, "write_part", before_rename)
    with pytest.raises(KeyboardInterrupt):
        sink.flush()
    assert len(sink.buffer) == 4 and not part_files(tmp_path)
    monkeypatch.setattr(store, "write_part", after_rename)
    with pytest.raises(KeyboardInterrupt):
        sink.flush()
    assert not sink.buffer and len(part_files(tmp_path)) == 1
    monkeypatch.setattr(store, "write_part", lambda r, p: (_ for _ in ()).throw(
        OSError(28, "No space left on device")))
    sink.add(_records(smoke, 2))
    with pytest.raises(InputError, match="No space left on device"):
        sink.flush()
    assert len(sink.buffer) == 2


def test_sigkill_leaves_no_orphans_and_recent_records(capsys, tmp_path) -> None:
    results = tmp_path / "res"
    proc = start_run(results, 0.25)
    try:
        kids = wait_for_workers(proc)
        t_workers = time.monotonic()
        while not part_files(records_dir(results, "smoke")) and proc.poll() is None \
                and time.monotonic() - t_workers < 30:
            time.sleep(0.02)
        # a part is on disk while the campaign is still running (not only at its end)
        assert proc.poll() is None, "the run ended before any part was written"
        assert part_files(records_dir(results, "smoke"))
        kids |= children(proc.pid)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.communicate()
    left = wait_dead(kids)
    assert not left, f"orphans after SIGKILL: {[_cmdline(p) for p in left]}"
    on_disk = _keys(results)
    assert 0 < len(on_disk) < SMOKE_RUNS and len(set(on_disk)) == len(on_disk)
    code, out, _ = run(["run", "smoke", "--no-memory", *OPTS, "--results-dir", results], capsys)
    assert code == 0 and f"{len(on_disk)} already recorded" in out
    assert sorted(_keys(results)) == sorted(set(_keys(results))) and \
        len(_keys(results)) == SMOKE_RUNS


# ---- 3: SIGTERM and a dying worker -------------------------------------------------------

def test_sigterm_flushes_and_exits_143(capsys, tmp_path) -> None:
    results = tmp_path / "res"
    out_dir = records_dir(results, "smoke")
    proc = start_run(results, 0.3)
    try:
        kids = wait_for_workers(proc)
        deadline = time.monotonic() + 30
        while not part_files(out_dir) and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
        written = len(_keys(results))  # records are flowing; more arrive into the buffer
        time.sleep(1.5)
        assert proc.poll() is None, "the run ended before SIGTERM"
        kids |= children(proc.pid)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 143, err
    assert "terminated by SIGTERM" in err and "Traceback" not in err
    assert not wait_dead(kids)
    on_disk = _keys(results)
    assert written < len(on_disk) < SMOKE_RUNS  # the buffer was flushed on SIGTERM
    assert len(set(on_disk)) == len(on_disk)
    code, out, _ = run(["run", "smoke", "--no-memory", *OPTS, "--results-dir", results], capsys)
    assert code == 0
    assert f"{SMOKE_RUNS - len(on_disk)} runs done, {len(on_disk)} already recorded" in out
    keys = _keys(results)
    assert len(keys) == len(set(keys)) == SMOKE_RUNS


def test_dead_worker_becomes_an_error_record(capsys, tmp_path, monkeypatch, smoke) -> None:
    prm = [r for r in smoke.runs if r.algorithm == "prm"]
    poison = prm[5].run_key
    monkeypatch.setenv(WORKER_EXIT_ENV, poison)
    args = ["run", "smoke", "--jobs", "2", "--algorithms", "prm", "--no-memory", *OPTS,
            "--results-dir", tmp_path]
    code, out, err = run(args, capsys)
    assert code == 0, err
    assert "16 runs done" in out and "1 errors" in out
    assert "1 run(s) turned into error records" in out
    assert "worker process died" in err and "Traceback" not in err
    rows = {r["run_key"]: r for r in read_records(records_dir(tmp_path, "smoke")).to_pylist()}
    assert sorted(rows) == sorted(r.run_key for r in prm) and len(_keys(tmp_path)) == 16
    dead = rows[poison]
    assert dead["status"] == "error" and "worker died" in dead["failure_reason"]
    assert "EXIT(70)" in dead["failure_reason"]
    assert all(r["status"] != "error" for k, r in rows.items() if k != poison)
    monkeypatch.delenv(WORKER_EXIT_ENV)  # the cause is gone: --retry-errors reruns it
    code, out, _ = run([*args, "--retry-errors"], capsys)
    assert code == 0 and "1 runs done, 15 already recorded, 0 errors" in out


def test_a_ceiling_above_the_free_cells_binds_at_the_free_cell_count():
    """A campaign's ceiling larger than a small map (movingai's 32x32 maps at 1000) is not an
    error: the roadmap holds every free cell, and the record keeps the design's ceiling."""
    import numpy as np

    from mira.evaluate.mission import evaluate_mission
    from mira.grid.occupancy import OccupancyGrid

    free = np.ones((6, 8), dtype=bool)
    free[2:4, 3] = False
    grid = OccupancyGrid(free)
    poses = np.array([[0, 0], [5, 7], [0, 7]])
    for alg in ("prm", "prm-star", "mira-prm"):
        ev = evaluate_mission(grid, poses, alg, np.random.default_rng(0), node_ceiling=100)
        assert ev.node_ceiling == 100 and ev.validated, alg
        assert ev.result.counters.nodes_resident_max <= grid.free_count == 46
    prm = evaluate_mission(grid, poses, "prm", np.random.default_rng(0), node_ceiling=100)
    assert prm.result.counters.nodes_resident_max == grid.free_count
