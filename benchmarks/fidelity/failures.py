"""Where the no-feedback roadmaps fail (docs/fidelity.md, "Where the failures are").

    .venv/bin/python benchmarks/fidelity/failures.py [--seeds 3]

For each configuration, on the same run keys as the pilots: the failed legs, how many have an
endpoint in a component of at most 3 nodes (an all but isolated pose), how many have both
endpoints in components of 10 or more (two large pieces of roadmap that never met), and how
many join the two halves of the bottleneck map (the wall is at columns 63-64).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from mira.campaign.manifest.load import load_manifest
from mira.evaluate.mission import planning_call
from mira.planners.graph.kernels import component_labels
from mira.run.one import run_poses

CONFIGS = [
    ("exp3", "ceiling-40", "prm", {}),
    ("exp3", "ceiling-40", "prm-star", {}),
    ("exp3", "ceiling-40", "structure-prm", {"priors.lam": 0.25}),
    ("exp3", "ceiling-40", "structure-prm", {}),
    ("exp3", "ceiling-40", "mission-static", {"priors.lam": 0.25}),
    ("exp3", "ceiling-40", "mission-static", {}),
    ("exp6", "cumulative", "uniform-prm", {}),
    ("exp6", "cumulative", "structure-prm", {"priors.lam": 0.25}),
    ("exp6", "cumulative", "structure-prm", {}),
]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--manifests-dir", default="/tmp/fid-manifests")
    args = ap.parse_args()
    print("| campaign | configuration | runs | failed legs | an endpoint in <= 3 nodes |"
          " both endpoints in >= 10 nodes | across the wall |")
    print("|---|---|---|---|---|---|---|")
    for exp, cond, algo, ov in CONFIGS:
        man = load_manifest(Path(args.manifests_dir) / exp)
        runs = [r for r in man.runs if r.algorithm == algo and r.condition == cond
                and r.seed < args.seeds]
        failed = small = large = across = 0
        for run in runs:
            grid = man.maps[run.map_id].grid
            poses = run_poses(man.missions[run.mission_id].poses, run)
            call = planning_call(grid, algo, overrides={**run.overrides_dict(), **ov},
                                 node_ceiling=run.node_ceiling)
            res = call(poses, run.rng(), 1e18)
            view = res.artifacts
            index = {tuple(c): i for i, c in enumerate(view.cells.tolist())}
            edges = np.array([[index[tuple(a)], index[tuple(b)]] for a, b in
                              view.edges.tolist()], dtype=np.int64).reshape(-1, 2)
            label = component_labels(len(view.cells), edges)
            size = np.bincount(label)
            for j, leg in enumerate(res.legs):
                if leg.success:
                    continue
                a, b = poses[j], poses[j + 1]
                sa, sb = size[label[index[tuple(a)]]], size[label[index[tuple(b)]]]
                failed += 1
                small += int(min(sa, sb) <= 3)
                large += int(min(sa, sb) >= 10)
                across += int((a[1] < 63) != (b[1] < 63))
        name = f"{algo} {json.dumps(ov)}" if ov else algo
        print(f"| {exp} {cond} | {name} | {len(runs)} | {failed} | {small} | {large} | "
              f"{across} |")


if __name__ == "__main__":
    main()
