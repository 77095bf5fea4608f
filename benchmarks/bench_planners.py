"""MIRA-PRM vs PRM vs grid A* on the same missions, and local repair vs full rebuild.

Planners: 96x128 `rooms` maps (seeds 0-3), 4 six-target missions each (the four Exp.9
patterns), ceiling 120, 3 planner seeds, all in this process. Repair: the three gate-closure
events, 6 eight-target cross-zone missions, 2 seeds, the closure applied before leg 5.
"""

from __future__ import annotations

import statistics
import zlib

import numpy as np
from _common import report

from mira.evaluate import evaluate_mission
from mira.grid.families import generate_map
from mira.grid.missions import generate_mission
from mira.planners.base import MapUpdate
from mira.warmup import warm_up

PATTERNS = ("cross-zone", "distributed", "clustered", "random")


def _rng(*fields) -> np.random.Generator:
    return np.random.default_rng([zlib.crc32(str(f).encode()) for f in fields])


def planners() -> None:
    """Median mission wall time and collision checks per algorithm, with ratios."""
    algs = ("mira-prm", "prm", "prm-star", "astar")
    walls = {a: [] for a in algs}
    checks = {a: [] for a in algs}
    ok = {a: 0 for a in algs}
    for map_seed in range(4):
        grid = generate_map("rooms", map_seed).grid
        for k, pattern in enumerate(PATTERNS):
            poses = generate_mission(grid, pattern, 6, 100 * map_seed + k).poses
            for seed in range(3):
                for alg in algs:  # interleaved, so drifts in machine load hit all alike
                    ev = evaluate_mission(grid, poses, alg, _rng(alg, map_seed, k, seed),
                                          node_ceiling=120)
                    walls[alg].append(ev.wall_time_s)
                    checks[alg].append(ev.result.counters.collision_checks)
                    ok[alg] += ev.validated
    med = {a: statistics.median(walls[a]) for a in algs}
    rows = [{"algorithm": a, "missions": len(walls[a]), "validated": ok[a],
             "median_wall_ms": 1e3 * med[a], "mira_over_this": med["mira-prm"] / med[a],
             "mean_collision_checks": float(np.mean(checks[a]))} for a in algs]
    report("planners_rooms_ceiling120", rows,
           notes="goals: mira-prm/prm <= 1.3 (paper 1.52); mira-prm/astar <= 1.0 (paper 1.14)")


def repair() -> None:
    """Event time and nodes added: local repair vs full rebuild on the same closures."""
    gm = generate_map("gate-closure", 0)
    rows = []
    for event in ("gate-lower", "gate-upper", "pcs-aisle"):
        stats = {"default": [], "full-rebuild": []}
        for mi in range(6):
            poses = generate_mission(gm.grid, "cross-zone", 8, mi, keep_out=gm.keep_out).poses
            update = [MapUpdate(4, gm.closures[event], event)]
            for seed in range(2):
                for profile, out in stats.items():
                    ev = evaluate_mission(gm.grid, poses, "mira-prm", _rng(event, mi, seed),
                                          profile=profile, updates=update)
                    e = ev.result.events[0]
                    out.append((e["event_time_s"], e["nodes_added"], e["collision_checks"],
                                ev.validated))
        loc, reb = (np.array(stats[p], dtype=float) for p in ("default", "full-rebuild"))
        rows.append({
            "closure": event, "runs": len(loc),
            "local_event_ms": 1e3 * float(np.median(loc[:, 0])),
            "rebuild_event_ms": 1e3 * float(np.median(reb[:, 0])),
            "local_over_rebuild_time": float(np.median(loc[:, 0]) / np.median(reb[:, 0])),
            "local_nodes": float(loc[:, 1].mean()), "rebuild_nodes": float(reb[:, 1].mean()),
            "local_checks": float(loc[:, 2].mean()), "rebuild_checks": float(reb[:, 2].mean()),
            "validated_local_rebuild": f"{int(loc[:, 3].sum())}/{int(reb[:, 3].sum())}",
        })
    report("repair_local_vs_rebuild", rows,
           notes="paper: event time -80%, nodes added 24-39 vs 420")


def main() -> None:
    """Run both measurements."""
    warm_up()
    planners()
    repair()


if __name__ == "__main__":
    main()
