"""The orchestrator: overhead per run against the planners' own time, --jobs 2 vs 1, and the
run loop's throughput on Exp.3 (runs/s, records/s).

Overhead = campaign wall time x workers minus the planners' summed wall_time_s, per run
(scheduling, validation and reference, record building and writing). Throughput: the full
Exp.9 manifest (864 keys) with 1 and 2 workers, into fresh result folders, in this process.

Exp.3 run loop: a fixed sample of Exp.3 run keys (MIRA_BENCH_EXP3_RUNS, default 2000, drawn
with seed 0 from its 25,200) through the real runner into fresh folders, with 1 and 2
workers, one run per task (`chunk_size=1`: every record its own process round trip, as the
runner shipped runs before) against the runner's adaptive chunks (the default), the two
interleaved pair by pair (MIRA_BENCH_REPEATS pairs, default 2; medians reported) so a drift
in the machine's load hits both. Per row: runs/s over the whole campaign (pool start-up
included), the steady rate (runs between the first and the last run's start), records/s
written to parts, the planners' own ms per run and the rest per run and worker (untimed steps
of the run, the runner), and the part files written. The part store alone: records/s of
`PartWriter` at 50 and at 1000 records per part. Each campaign starts its own worker pool
(like `mira run`), so runs/s and cpu include the pool's start-up and the workers' warm-up;
the steady rate does not. The ceiling: a bare `run_one` loop in this process over the same
keys (no runner at all), times the workers.

MIRA_BENCH_BASELINE_RUNNER=<module> adds a row for another runner's `run_campaign` (a copy of
an earlier mira/run on PYTHONPATH, say), measured in the same rounds: before/after in one
command. MIRA_BENCH_PAPER=1 adds an estimate of the runs of `make paper` (Exp.1-9: 109,520
run keys, the manifests' 143,312 expected records): a sample of each campaign
(MIRA_BENCH_PAPER_RUNS keys, default 300) at 2 workers, its run keys over its steady rate
plus its start-up, and the same from its CPU per run over 2 cores.
"""

from __future__ import annotations

import dataclasses
import os
import random
import statistics
import tempfile
import time
from pathlib import Path

from _common import report

from mira.pipeline import PAPER_EXPERIMENTS, ensure_manifest
from mira.records.parts import part_files, read_frame
from mira.records.schema import records_dir
from mira.run.campaign import run_campaign
from mira.run.one import failed_record, run_one
from mira.run.store import PartWriter
from mira.warmup import warm_up

EXP3_RUNS = int(os.environ.get("MIRA_BENCH_EXP3_RUNS", "2000"))
REPEATS = int(os.environ.get("MIRA_BENCH_REPEATS", "2"))
PAPER_RUNS = int(os.environ.get("MIRA_BENCH_PAPER_RUNS", "300"))
MODES = {"one run per task": 1, "adaptive chunks": None}
"""Label -> `chunk_size` of run_campaign."""
BASELINE = os.environ.get("MIRA_BENCH_BASELINE_RUNNER", "")
"""A module with another `run_campaign` (e.g. a copy of an earlier runner, importable by the
workers too: on PYTHONPATH): measured in the same rounds as a third row, `baseline`."""


def _campaign(experiment: str, jobs: int, memory: bool) -> tuple[float, float, int]:
    """(wall s, summed planner s, runs) of one fresh campaign."""
    manifest = ensure_manifest(experiment)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        run_campaign(manifest, Path(tmp), jobs=jobs, progress=False, measure_memory=memory)
        wall = time.perf_counter() - t0
        df = read_frame(records_dir(Path(tmp), manifest.experiment))
    return wall, float(df.wall_time_s.sum()), len(df)


def sample(experiment: str, n: int):
    """The experiment's manifest cut to `n` of its run keys (seed 0), or all when fewer."""
    manifest = ensure_manifest(experiment)
    runs = manifest.runs
    if n < len(runs):
        runs = tuple(random.Random(0).sample(runs, n))
    return dataclasses.replace(manifest, runs=tuple(runs), expected_records=len(runs))


def _cpu_s() -> dict[int, float]:
    """CPU seconds (user + system) of this process and each of its live descendants (the
    pool's workers), by pid; only this process without psutil."""
    here = os.times()
    out = {os.getpid(): here.user + here.system}
    try:
        import psutil
    except ImportError:
        return out
    for child in psutil.Process().children(recursive=True):
        try:
            t = child.cpu_times()
        except psutil.Error:
            continue
        out[child.pid] = t.user + t.system
    return out


def fresh_pool() -> None:
    """Stop the loky workers an earlier campaign left, so each campaign starts its own pool
    (as `mira run` does): every row pays the same start-up, in wall time and in CPU."""
    from joblib.externals.loky import reusable_executor

    executor = reusable_executor._executor
    if executor is not None:
        executor.shutdown(wait=True)


def loop_rates(manifest, jobs: int, chunk_size: int | None, runner=run_campaign) -> dict:
    """One fresh campaign of `manifest` (its own worker pool): rates and where the time
    went."""
    fresh_pool()
    with tempfile.TemporaryDirectory() as tmp:
        cpu0 = _cpu_s()
        t0 = time.perf_counter()
        summary = runner(manifest, Path(tmp), jobs=jobs, progress=False,
                         measure_memory=True, chunk_size=chunk_size)
        wall = time.perf_counter() - t0
        cpu1 = _cpu_s()
        out = records_dir(Path(tmp), manifest.experiment)
        parts = len(part_files(out))
        df = read_frame(out, ["run_key", "wall_time_s", "started_at"])
    n = len(df)
    assert n == len(manifest.runs) == df.run_key.nunique(), "a key missing or twice"
    starts = df.started_at.sort_values()
    span = max((starts.iloc[-1] - starts.iloc[0]).total_seconds(), 1e-9)
    planner = float(df.wall_time_s.sum())
    cpu = sum(v - cpu0.get(pid, 0.0) for pid, v in cpu1.items())
    return {"runs_per_s": n / wall, "steady_runs_per_s": (n - 1) / span,
            "records_per_s": n / wall, "wall_s": wall, "planner_ms_per_run": 1e3 * planner / n,
            "rest_ms_per_run": 1e3 * (span * summary.workers - planner) / n,
            "cpu_ms_per_run": 1e3 * cpu / n, "parts": parts}


def bare_rate(manifest) -> float:
    """Runs/s of `run_one` over the manifest's runs in a loop in this process, no runner: the
    rate one worker reaches at best (the planners' time and the run's untimed steps)."""
    from mira.run.tasks import TaskFactory

    factory = TaskFactory(manifest, measure_memory=True)
    runs = sorted(manifest.runs, key=lambda r: (r.map_id, r.mission_id))
    context = factory.context(runs)
    t0 = time.perf_counter()
    for run in runs:
        run_one(context, run, True)
    return len(runs) / (time.perf_counter() - t0)


def exp3_loop() -> None:
    """Exp.3: one run per task against adaptive chunks, interleaved, 1 and 2 workers, with
    the bare `run_one` loop as the ceiling (x workers)."""
    manifest = sample("exp3", EXP3_RUNS)
    modes = {label: (chunk, run_campaign) for label, chunk in MODES.items()}
    if BASELINE:
        import importlib

        modes = {"baseline": (None, importlib.import_module(BASELINE).run_campaign), **modes}
    for _, runner in modes.values():  # the pool and the planners' warm-up
        loop_rates(sample("exp3", 50), 2, None, runner)
    bare_rate(sample("exp3", 50))
    rows = []
    for jobs in (1, 2):
        got: dict[str, list[dict]] = {m: [] for m in modes}
        bare = []
        for _ in range(max(1, REPEATS)):
            for label, (chunk, runner) in modes.items():
                got[label].append(loop_rates(manifest, jobs, chunk, runner))
            bare.append(bare_rate(manifest))
        base = statistics.median(r["runs_per_s"] for r in got["one run per task"])
        ceiling = jobs * statistics.median(bare)
        for label, results in got.items():
            row = {"runner": label, "jobs": jobs, "runs": len(manifest.runs)}
            for key in results[0]:
                row[key] = float(statistics.median(r[key] for r in results))
            row["parts"] = int(row["parts"])
            row["vs_one_per_task"] = row["runs_per_s"] / base
            row["of_ceiling"] = row["steady_runs_per_s"] / ceiling
            rows.append(row)
    report("runner_exp3_loop", rows, notes=(
        (f"baseline: {BASELINE}.run_campaign; " if BASELINE else "")
        + f"{len(manifest.runs)} Exp.3 keys (seed 0), medians of {max(1, REPEATS)} interleaved "
        "rounds; rest = (steady span x workers - planners' time) / runs; cpu = the runner's "
        "and its workers' CPU per run; of_ceiling = steady runs/s over workers x the runs/s "
        "of a bare run_one loop (no runner) in the same rounds. Goal: 3x the runs/s of one "
        "run per task, which the ceiling bounds (the planners' own time)"))


def store_rates() -> None:
    """Records/s the part store writes at 50 and 1000 records per part."""
    manifest = sample("exp3", 2000)
    records = [failed_record(manifest, r, "bench record") for r in manifest.runs]
    rows = []
    for batch in (50, 1000):
        with tempfile.TemporaryDirectory() as tmp:
            sink = PartWriter(Path(tmp), batch_size=batch, interval_s=1e9)
            t0 = time.perf_counter()
            for i in range(0, len(records), 25):
                sink.add(records[i:i + 25])
            sink.close()
            wall = time.perf_counter() - t0
        rows.append({"records_per_part": batch, "records": len(records),
                     "records_per_s": len(records) / wall, "parts": sink.parts_written})
    report("runner_store", rows, notes="error records (the store's cost, not a run's)")


def paper_estimate() -> None:
    """The runs of `make paper` at 2 workers, from a sample of each campaign: by its steady
    wall-clock rate, and by its CPU per run over 2 cores (what 2 idle cores would take);
    with a baseline runner, both runners in turn on each campaign."""
    runners = {"adaptive chunks": run_campaign}
    if BASELINE:
        import importlib

        runners = {"baseline": importlib.import_module(BASELINE).run_campaign, **runners}
    rows: dict[str, list[dict]] = {label: [] for label in runners}
    for name in PAPER_EXPERIMENTS:
        full = ensure_manifest(name)
        part = sample(name, PAPER_RUNS)
        loop_rates(sample(name, 20), 2, None)  # compile what its planners need, once
        for label, runner in runners.items():
            got = loop_rates(part, 2, None, runner)
            startup = max(0.0, got["wall_s"] - len(part.runs) / got["steady_runs_per_s"])
            rows[label].append({
                "runner": label, "experiment": name, "records": len(full.runs),
                "steady_runs_per_s": got["steady_runs_per_s"],
                "cpu_ms_per_run": got["cpu_ms_per_run"], "startup_s": startup,
                "estimated_min": (startup + len(full.runs) / got["steady_runs_per_s"]) / 60,
                "cpu_estimated_min": (startup + len(full.runs) * got["cpu_ms_per_run"]
                                      / 2e3) / 60})
    out = []
    for label, got in rows.items():
        n = sum(r["records"] for r in got)
        est, cpu_est = (sum(r[k] for r in got) for k in ("estimated_min", "cpu_estimated_min"))
        out += got + [{
            "runner": label, "experiment": "total", "records": n,
            "steady_runs_per_s": n / (60 * est),
            "cpu_ms_per_run": sum(r["records"] * r["cpu_ms_per_run"] for r in got) / n,
            "startup_s": sum(r["startup_s"] for r in got), "estimated_min": est,
            "cpu_estimated_min": cpu_est}]
    report("runner_paper_estimate", out, notes=(
        f"{PAPER_RUNS} keys of each campaign at 2 workers; the runs only (not the analysis "
        "and reports of `mira paper`); cpu_estimated: the CPU per run on 2 idle cores"))


def main() -> None:
    """Overhead on the smoke campaign (1 worker), Exp.9 throughput at 1 and 2 workers, the
    Exp.3 run loop, the part store (and, asked for, the paper's estimate)."""
    warm_up()
    rows = []
    _campaign("smoke", 1, False)  # start-up costs (imports, worker pool) out of the way
    for memory in (False, True):
        wall, planner, n = _campaign("smoke", 1, memory)
        rows.append({"measure": f"smoke overhead per run, 1 worker, memory pass {memory}",
                     "runs": n, "planner_ms_per_run": 1e3 * planner / n,
                     "overhead_ms_per_run": 1e3 * (wall - planner) / n,
                     "overhead_over_planner": (wall - planner) / planner})
    report("runner_overhead", rows, notes="goal: overhead < 5% of the planners' time")
    rows = []
    walls = {}
    for jobs in (1, 2):
        wall, planner, n = _campaign("exp9", jobs, True)
        walls[jobs] = wall
        rows.append({"campaign": "exp9", "jobs": jobs, "runs": n, "wall_s": wall,
                     "runs_per_s": n / wall, "speedup_vs_1": walls[1] / wall})
    report("runner_throughput", rows, notes="goal: jobs 2 >= 1.8x jobs 1 (2 cores)")
    exp3_loop()
    store_rates()
    if os.environ.get("MIRA_BENCH_PAPER") == "1":
        paper_estimate()


if __name__ == "__main__":
    main()
