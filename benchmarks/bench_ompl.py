"""OMPL's planners (the `ompl` extra) against ours on the Exp.9 core missions, in one command.

`python benchmarks/bench_ompl.py [--seeds 3] [--pairs prm,prm-star,rrt,rrt-star]`: the
committed Exp.9 manifest's 48 missions (12 maps) x seeds, at ceiling 120 for the roadmaps
(ceiling-exempt trees run without one), each pair interleaved mission by mission so machine
load hits both sides alike; median wall time per mission, validated count, and the ratio
OMPL / ours. Pairs (docs/ompl.md): prm / ompl-prm and prm-star / ompl-prm-star node-matched,
rrt / ompl-rrt-connect (first solution) and rrt-star / ompl-rrt-star, ompl-bit-star
(time per leg as in experiments/ompl.yaml).
"""

from __future__ import annotations

import argparse
import statistics
import zlib

import numpy as np
from _common import report

from mira.evaluate.mission import evaluate_mission
from mira.pipeline import ensure_manifest
from mira.warmup import warm_up

PAIRS: dict[str, tuple[tuple[str, dict | None], ...]] = {
    "prm": (("ompl-prm", None),),
    "prm-star": (("ompl-prm-star", None),),
    "rrt": (("ompl-rrt-connect", None),),
    "rrt-star": (("ompl-rrt-star", {"time_per_leg_s": 0.12}),
                 ("ompl-bit-star", {"time_per_leg_s": 0.12})),
}
"""Our planner -> its OMPL counterparts (with experiments/ompl.yaml's overrides)."""
CEILING = 120


def _rng(*fields) -> np.random.Generator:
    return np.random.default_rng([zlib.crc32(str(f).encode()) for f in fields])


def main() -> None:
    """Median mission time and validated count per planner, OMPL / ours per pair."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--pairs", default=",".join(PAIRS))
    args = ap.parse_args()
    ours = [p.strip() for p in args.pairs.split(",") if p.strip()]
    warm_up()
    manifest = ensure_manifest("exp9")
    missions = [(mid, manifest.maps[m.map_id].grid, m.poses)
                for mid, m in sorted(manifest.missions.items())]
    rows = []
    for mine in ours:
        algs = [(mine, None), *PAIRS[mine]]
        walls: dict[str, list[float]] = {a: [] for a, _ in algs}
        ok = {a: 0 for a, _ in algs}
        for key, grid, poses in missions:
            for seed in range(args.seeds):
                for alg, overrides in algs:
                    ev = evaluate_mission(grid, poses, alg, _rng(alg, key, seed), seed=seed,
                                          node_ceiling=CEILING, overrides=overrides)
                    walls[alg].append(ev.wall_time_s)
                    ok[alg] += ev.validated
        base = statistics.median(walls[mine])
        for alg, overrides in algs:
            med = statistics.median(walls[alg])
            rows.append({"pair": mine, "algorithm": alg, "overrides": str(overrides or {}),
                         "missions": len(walls[alg]), "validated": ok[alg],
                         "median_ms": 1e3 * med, "over_ours": med / base if base else np.nan})
    report("ompl_exp9_core", rows,
           notes=f"Exp.9 core missions x {args.seeds} seeds, roadmaps at ceiling {CEILING}; "
                 "over_ours = median time / our planner's median time")


if __name__ == "__main__":
    main()
