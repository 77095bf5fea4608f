"""The orchestrator: overhead per run against the planners' own time, and --jobs 2 vs 1.

Overhead = campaign wall time x workers minus the planners' summed wall_time_s, per run
(scheduling, validation and reference, record building and writing). Throughput: the full
Exp.9 manifest (864 keys) with 1 and 2 workers, into fresh result folders, in this process.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from _common import report

from mira.records.parts import read_frame
from mira.records.schema import records_dir
from mira.run.campaign import run_campaign
from mira.warmup import warm_up
from mira.pipeline import ensure_manifest


def _campaign(experiment: str, jobs: int, memory: bool) -> tuple[float, float, int]:
    """(wall s, summed planner s, runs) of one fresh campaign."""
    manifest = ensure_manifest(experiment)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        run_campaign(manifest, Path(tmp), jobs=jobs, progress=False, measure_memory=memory)
        wall = time.perf_counter() - t0
        df = read_frame(records_dir(Path(tmp), manifest.experiment))
    return wall, float(df.wall_time_s.sum()), len(df)


def main() -> None:
    """Overhead on the smoke campaign (1 worker) and Exp.9 throughput at 1 and 2 workers."""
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


if __name__ == "__main__":
    main()
