"""The JSON Lines overhead of an external planner program (issue 14; goal <= 1 ms per mission).

The example planner (examples/straight_line_planner.py) reports its own compute time as
`diagnostics.planner_time_s` (from reading a request line to just before writing the answer);
MIRA's timer is the one the evaluation uses, around `plan_mission` (on a cache-free grid copy,
as `evaluate_mission` plans). Overhead = MIRA's time - the program's own time: building and
writing the request, the pipe both ways, the program's JSON parsing and writing, and MIRA
reading, checking and converting the answer. `round_trip_s` (write request -> read answer) is
shown too. Same missions, same process: the Exp.9 manifest's 48 missions x 3 seeds, after one
untimed pass that starts the program and writes each map's .npy file once (the first mission
on a map in a worker pays that write, about 0.1 ms on these 96x128 maps).
"""

from __future__ import annotations

import statistics
import sys
import time
import zlib
from pathlib import Path

import numpy as np
from _common import report

from mira.evaluate.mission import fresh_grid
from mira.pipeline import ensure_manifest
from mira.planners.base import Budget
from mira.planners.command import CommandPlanner

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "straight_line_planner.py"
GOAL_MS = 1.0


def _rng(*fields) -> np.random.Generator:
    return np.random.default_rng([zlib.crc32(str(f).encode()) for f in fields])


def overhead() -> None:
    """Median per-mission overhead of the protocol with the example planner."""
    manifest = ensure_manifest("exp9")
    missions = [(mid, manifest.maps[m.map_id].grid, m.poses)
                for mid, m in sorted(manifest.missions.items())]
    planner = CommandPlanner("straight-line", [sys.executable, str(EXAMPLE)], ROOT)
    planner.prepare()
    for mid, grid, poses in missions:  # untimed: map files written, program warm
        planner.plan_mission(grid, poses, _rng(mid), Budget(), time.perf_counter() + 60)
    wall, own, trip, ok = [], [], [], 0
    for seed in range(3):
        for mid, grid, poses in missions:
            g = fresh_grid(grid)
            rng = _rng(mid, seed)
            t0 = time.perf_counter()
            res = planner.plan_mission(g, poses, rng, Budget(), t0 + 60.0)
            wall.append(time.perf_counter() - t0)
            own.append(float(res.diagnostics["planner_time_s"]))
            trip.append(float(res.diagnostics["round_trip_s"]))
            ok += res.success
    over = [w - o for w, o in zip(wall, own, strict=True)]
    pipe = [t - o for t, o in zip(trip, own, strict=True)]
    med = 1e3 * statistics.median(over)
    rows = [{
        "missions": len(wall), "straight_ok": ok,
        "mira_timer_ms": 1e3 * statistics.median(wall),
        "planner_own_ms": 1e3 * statistics.median(own),
        "overhead_ms": med,
        "overhead_p90_ms": 1e3 * float(np.quantile(over, 0.9)),
        "round_trip_minus_own_ms": 1e3 * statistics.median(pipe),
        "goal_ms": GOAL_MS, "met": med <= GOAL_MS,
    }]
    report("command_jsonl_overhead", rows,
           notes="overhead = MIRA's timer around plan_mission - the program's own "
                 "planner_time_s, median per mission (goal <= 1 ms); round_trip_minus_own = "
                 "the pipe and the program's JSON alone")


def main() -> None:
    """Run the measurement."""
    overhead()


if __name__ == "__main__":
    main()
