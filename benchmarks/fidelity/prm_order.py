"""Pilot (docs/ompl.md, "Is our PRM a fair PRM?"): does the build order explain why OMPL's
k = 10 PRM connects more than ours at the same node count?

Ours connects every node to its k nearest among all nodes at once; OMPL adds milestones one
at a time, each to its k nearest among those so far. This runs our PRM both ways on the
`ompl` manifest's own prm run keys (same missions, seeds and samples; only the build order
differs) and prints validated success. Pilot only: the planner is not changed.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from mira.campaign.manifest import load_manifest  # noqa: E402
from mira.planners.base import Budget  # noqa: E402
from mira.planners.graph.roadmap import Roadmap  # noqa: E402
from mira.planners.prm import PRMPlanner, sample_uniform  # noqa: E402
from mira.run.one import run_inputs  # noqa: E402
from mira.validate.validator import validate_mission  # noqa: E402
from mira.warmup import warm_up  # noqa: E402


class IncrementalPRM(PRMPlanner):
    """Our PRM, but each node joins connected to its k nearest among the nodes before it."""

    def build(self, grid, reserved, n, rng, times):
        cells = np.vstack([reserved, sample_uniform(grid, reserved, n - len(reserved), rng)])
        rm = Roadmap(grid, capacity=len(cells), neighbours=self.neighbours)
        rm.insert_and_connect(cells, self.k_for(len(cells)))
        return rm


def main() -> None:
    manifest = load_manifest(ROOT / "manifests" / "ompl")
    warm_up()
    for label, planner in (("batch (ours)", PRMPlanner(k=10)),
                           ("incremental (OMPL's order)", IncrementalPRM(k=10))):
        runs = [r for r in manifest.runs if r.algorithm == "prm"]
        ok, t0 = 0, time.perf_counter()
        for run in runs:
            fmap, poses, _ = run_inputs(manifest, run)
            res = planner.plan_mission(fmap.grid, poses, run.rng(), Budget(run.node_ceiling),
                                       time.perf_counter() + 60)
            legs = [leg.waypoints for leg in res.legs]
            ok += bool(res.success and validate_mission(fmap.grid, poses, legs).valid)
        print(f"{label:28s} validated {ok}/{len(runs)} ({100 * ok / len(runs):.1f}%), "
              f"{(time.perf_counter() - t0) / len(runs) * 1000:.2f} ms per mission")


if __name__ == "__main__":
    main()
