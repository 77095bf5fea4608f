"""Every planner family on the development layouts, beside the paper's Table S1 (Exp.7 style).

Regular, cross-zone and bottleneck maps, 4 eight-target `random` missions each, 2 planner
seeds, no ceiling (each family's own profile), all in this process. Median mission time as a
ratio to MIRA-PRM's on the same missions, and the mean A*-reference ratio of validated runs.
This is a profile comparison, not a matched-computation ranking (as in the paper).
"""

from __future__ import annotations

import statistics
import zlib

import numpy as np
from _common import report

from mira.evaluate.mission import evaluate_mission
from mira.grid.families import generate_map
from mira.grid.missions import generate_mission
from mira.planners.registry import REGISTRY
from mira.warmup import warm_up

# The paper's Table S1: success %, mean time (s), mean A*-reference ratio.
PAPER = {
    "mira-prm": (100.00, 0.06533, 1.01527), "prm": (99.86, 0.03826, 1.04989),
    "prm-star": (100.00, 0.08999, 1.02591), "le-hg-prm": (100.00, 0.45061, 1.02722),
    "hg-prm": (99.72, 0.29175, 1.03670), "rrt": (100.00, 0.03776, 1.11373),
    "rrt-star": (100.00, 12.21445, 1.00147), "mmd-rrt": (100.00, 0.08849, 1.15354),
    "prm-rebuild": (99.17, 0.27860, 1.04768), "astar": (100.00, 0.05729, 1.00000),
    "iapf": (35.56, 8.28443, 1.02412),
}


def main() -> None:
    """Run every family on the same missions and print the side-by-side table."""
    warm_up()
    algs = [a for a in PAPER if a in REGISTRY]
    walls = {a: [] for a in algs}
    ratios = {a: [] for a in algs}
    ok = {a: 0 for a in algs}
    for family in ("regular", "cross-zone", "bottleneck"):
        grid = generate_map(family, 0).grid
        for mi in range(4):
            poses = generate_mission(grid, "random", 8, 10 + mi).poses
            for seed in range(2):
                for alg in algs:
                    ev = evaluate_mission(grid, poses, alg, np.random.default_rng(
                        [zlib.crc32(alg.encode()), mi, seed, zlib.crc32(family.encode())]))
                    walls[alg].append(ev.wall_time_s)
                    ok[alg] += ev.validated
                    if ev.validated:
                        ratios[alg].append(ev.ref_ratio)
    base = statistics.median(walls["mira-prm"])
    rows = []
    for alg in algs:
        med = statistics.median(walls[alg])
        p_ok, p_t, p_r = PAPER[alg]
        rows.append({
            "algorithm": alg, "runs": len(walls[alg]),
            "success_pct": 100.0 * ok[alg] / len(walls[alg]), "paper_success_pct": p_ok,
            "median_time_ms": 1e3 * med, "paper_mean_time_ms": 1e3 * p_t,
            "time_over_mira": med / base, "paper_time_over_mira": p_t / PAPER["mira-prm"][1],
            "ref_ratio": float(np.mean(ratios[alg])) if ratios[alg] else float("nan"),
            "paper_ref_ratio": p_r, "ratio_units": len(ratios[alg]),
        })
    report("families_dev_layouts", rows,
           notes="goal: rrt-star ref_ratio <= 1.01 at a median time <= 1.22 s (paper 12.2 s)")


if __name__ == "__main__":
    main()
