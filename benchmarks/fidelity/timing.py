"""Time cost of the adopted readings, interleaved on the same runs (docs/fidelity.md, "Cost").

    .venv/bin/python benchmarks/fidelity/timing.py [exp9|exp3|exp6] [--reps 3]

For every run key of the chosen campaign's slice (Exp.9 core, Exp.3 ceiling 40, Exp.6
cumulative), each configuration plans the run `reps` times, configurations interleaved run by
run so machine-load drifts hit all alike; the table gives the median over runs of each run's
fastest wall time, and the ratio to the first configuration.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from mira.campaign.manifest.load import load_manifest
from mira.evaluate.mission import planning_call
from mira.run.one import run_poses
from mira.warmup import warm_up

SLICES = {"exp9": ("core", 3), "exp3": ("ceiling-40", 4), "exp6": ("cumulative", 4)}
CONFIGS = [
    ("mira-prm, lam 0.25 (before)", "mira-prm", {"priors.lam": 0.25}),
    ("mira-prm, lam 1 (adopted)", "mira-prm", {}),
    ("mira-prm, accepted k (not adopted)", "mira-prm", {"neighbours": "accepted"}),
    ("prm (default, candidates)", "prm", {}),
    ("prm, accepted k (not adopted)", "prm", {"neighbours": "accepted"}),
    ("prm-star (default, candidates)", "prm-star", {}),
]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("experiment", nargs="?", default="exp9", choices=sorted(SLICES))
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--manifests-dir", default="/tmp/fid-manifests")
    args = ap.parse_args()
    warm_up()
    man = load_manifest(Path(args.manifests_dir) / args.experiment)
    cond, seeds = SLICES[args.experiment]
    base = [r for r in man.runs if r.condition == cond and r.algorithm == "mira-prm"
            and r.seed < seeds]
    times = {label: [] for label, _, _ in CONFIGS}
    calls = {}
    for run in base:
        fmap = man.maps[run.map_id]
        poses = run_poses(man.missions[run.mission_id].poses, run)
        for label, algo, ov in CONFIGS:
            key = (label, run.map_id)
            if key not in calls:
                calls[key] = planning_call(fmap.grid, algo, overrides={**run.overrides_dict(),
                                                                       **ov},
                                           node_ceiling=run.node_ceiling)
                calls[key](poses, run.rng(), time.perf_counter() + 60)  # warm
            best = float("inf")
            for _ in range(args.reps):
                t0 = time.perf_counter()
                calls[key](poses, run.rng(), t0 + 60)
                best = min(best, time.perf_counter() - t0)
            times[label].append(best)
    ref = statistics.median(times[CONFIGS[0][0]])
    print(f"{args.experiment} {cond}: {len(base)} runs, best of {args.reps}, interleaved\n")
    print("| configuration | median ms | vs first |")
    print("|---|---|---|")
    for label, _, _ in CONFIGS:
        med = statistics.median(times[label])
        print(f"| {label} | {1000 * med:.2f} | {med / ref:.2f} |")


if __name__ == "__main__":
    main()
