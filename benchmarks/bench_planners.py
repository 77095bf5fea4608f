"""MIRA-PRM against PRM, PRM* and grid A* on the same missions, at scale, and under closures.

Four goals of issue 9, each ratio from both sides run in this process on the same missions,
interleaved so that drifts in machine load hit every planner alike:
- Exp.9 core: the committed manifest's 48 missions (12 maps) x 3 seeds at ceiling 120;
  median mission time of MIRA-PRM over PRM (goal <= 1.3), PRM* (<= 1.0) and A* (<= 1.0).
- Scaling: the three 512x512 shared Moving AI maps, 4 six-target missions x 3 seeds at
  ceiling 400; MIRA-PRM / PRM median mission time (goal <= 1.5).
- Repair: the three gate-closure events, 6 eight-target missions x 2 seeds, closure before
  leg 5; local repair's event time over a full rebuild's (goal <= 0.3).
"""

from __future__ import annotations

import statistics
import zlib

import numpy as np
from _common import MOVINGAI_DIR, report

from mira.evaluate.mission import evaluate_mission
from mira.grid.families import generate_map
from mira.grid.map_files import load_grid
from mira.grid.missions import generate_mission
from mira.pipeline import ensure_manifest
from mira.planners.base import MapUpdate
from mira.warmup import warm_up

PATTERNS = ("cross-zone", "distributed", "clustered", "random")
SHARED_MAPS = MOVINGAI_DIR
LARGE = ("room/8room_000", "random/random512-10-0", "maze/maze512-4-0")


def _rng(*fields) -> np.random.Generator:
    return np.random.default_rng([zlib.crc32(str(f).encode()) for f in fields])


def _medians(missions, algs, ceiling: int) -> tuple[dict, dict, dict]:
    """Median wall time, validated count and median time breakdown per algorithm."""
    walls = {a: [] for a in algs}
    ok = {a: 0 for a in algs}
    parts = {a: [] for a in algs}
    for key, grid, poses in missions:
        for seed in range(3):
            for alg in algs:
                name, _, profile = alg.partition(":")
                ev = evaluate_mission(grid, poses, name, _rng(alg, key, seed),
                                      node_ceiling=ceiling, profile=profile or None)
                walls[alg].append(ev.wall_time_s)
                ok[alg] += ev.validated
                parts[alg].append(vars(ev.result.times))
    med = {a: statistics.median(walls[a]) for a in algs}
    breakdown = {a: {k: statistics.median(p[k] for p in parts[a]) for k in parts[a][0]}
                 for a in algs}
    return med, ok, breakdown


def exp9_core() -> None:
    """MIRA-PRM / PRM, PRM*, A* on the Exp.9 core missions at ceiling 120."""
    manifest = ensure_manifest("exp9")
    missions = [(mid, manifest.maps[m.map_id].grid, m.poses)
                for mid, m in sorted(manifest.missions.items())]
    algs = ("mira-prm", "mira-prm:paper", "prm", "prm-star", "astar")
    med, ok, parts = _medians(missions, algs, 120)
    goals = {"prm": 1.3, "prm-star": 1.0, "astar": 1.0}
    rows = [{"algorithm": a, "missions": 3 * len(missions), "validated": ok[a],
             "median_ms": 1e3 * med[a], "mira_over_this": med["mira-prm"] / med[a],
             "paper_over_this": med["mira-prm:paper"] / med[a], "goal": goals.get(a, "-"),
             **{f"{k}_ms": 1e3 * v for k, v in parts[a].items()}} for a in algs]
    report("planners_exp9_core_ceiling120", rows,
           notes="mira-prm = the default profile; mira-prm:paper = the paper's reading (Exp.9's). "
                 "goals: mira-prm/prm <= 1.3 (paper 1.52), /prm* <= 1.0 (paper 0.86), "
                 "/astar <= 1.0 (paper 1.14); per-map preparation is outside every planner's "
                 "time alike")


def scaling() -> None:
    """MIRA-PRM / PRM at ceiling 400 on the three 512x512 shared maps."""
    rows = []
    for name in LARGE:
        path = SHARED_MAPS / f"{name}.map"
        if not path.exists():
            print(f"skipped {name}: {path} not found")
            continue
        grid = load_grid(path)
        missions = [(f"{name}-{k}", grid, generate_mission(grid, p, 6, k).poses)
                    for k, p in enumerate(PATTERNS)]
        med, ok, parts = _medians(missions, ("mira-prm", "prm"), 400)
        rows.append({"map": name, "missions": 12, "mira_ms": 1e3 * med["mira-prm"],
                     "prm_ms": 1e3 * med["prm"], "mira_over_prm": med["mira-prm"] / med["prm"],
                     "goal": 1.5, "validated_mira_prm": f"{ok['mira-prm']}/{ok['prm']}",
                     **{f"mira_{k}_ms": 1e3 * v for k, v in parts["mira-prm"].items()}})
    if rows:
        report("planners_scaling_512_ceiling400", rows,
               notes="goal: mira-prm/prm <= 1.5 on every 512x512 map")


def repair() -> None:
    """Event time and nodes added: local repair vs full rebuild on the same closures."""
    gm = generate_map("gate-closure", 0)
    rows = []
    for event in ("gate-lower", "gate-upper", "pcs-aisle"):
        stats = {"paper": [], "default": [], "full-rebuild": []}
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
        loc, dft, reb = (np.array(stats[p], dtype=float)
                         for p in ("paper", "default", "full-rebuild"))
        rows.append({
            "closure": event, "runs": len(loc),
            "local_event_ms": 1e3 * float(np.median(loc[:, 0])),
            "rebuild_event_ms": 1e3 * float(np.median(reb[:, 0])),
            "local_over_rebuild_time": float(np.median(loc[:, 0]) / np.median(reb[:, 0])),
            "default_over_rebuild_time": float(np.median(dft[:, 0]) / np.median(reb[:, 0])),
            "goal": 0.3,
            "local_nodes": float(loc[:, 1].mean()), "rebuild_nodes": float(reb[:, 1].mean()),
            "local_checks": float(loc[:, 2].mean()), "rebuild_checks": float(reb[:, 2].mean()),
            "validated_local_rebuild": f"{int(loc[:, 3].sum())}/{int(reb[:, 3].sum())}",
        })
    report("repair_local_vs_rebuild", rows,
           notes="local = the paper profile's local repair (default_over_rebuild: the default "
                 "profile's); goal: local/rebuild event time <= 0.3 (paper about -80%); "
                 "paper nodes added 24-39 vs 420")


def main() -> None:
    """Run the three measurements."""
    warm_up()
    exp9_core()
    scaling()
    repair()


if __name__ == "__main__":
    main()
