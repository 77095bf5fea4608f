"""Pilot harness for docs/fidelity.md: run planner configurations on a frozen manifest's runs.

Each configuration is `label=algorithm` or `label=algorithm:{json overrides}`. It runs on the
manifest's own run keys for that algorithm (same missions, same seeds: each run keeps the RNG
of its run key, so "before" and "after" differ only by the overrides). Success is the
planner's mission success, re-checked by the independent validator unless the pilot-only
collision switch `--collision open` is on (then the validator, which keeps the project's
closed-square model, would reject corner contacts by design, so only planner success is
counted).

`--collision open` is a pilot-only reading of the collision model: a segment that only
touches a cell's corner does not collide. It replaces `segment_free` in this process only
(with its own numba cache folder, so no compiled code of the project is touched).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _open_collision() -> None:
    """Install the open-square reading of segment_free in every module that imported it."""
    os.environ["NUMBA_CACHE_DIR"] = "/tmp/fid-numba-open"
    from numba import njit

    import mira.planners.geometry.collision as col

    _cell_ok = col._cell_ok

    @njit(cache=True, nogil=True)
    def segment_free_open(free, r0, c0, r1, c1):
        if not _cell_ok(free, r0, c0):
            return False
        dr = r1 - r0
        dc = c1 - c0
        sy = 1 if dr > 0 else (-1 if dr < 0 else 0)
        sx = 1 if dc > 0 else (-1 if dc < 0 else 0)
        ay = abs(dr)
        ax = abs(dc)
        r = r0
        c = c0
        i = 0
        j = 0
        while i < ax or j < ay:
            if i < ax and j < ay:
                cmp = (2 * i + 1) * ay - (2 * j + 1) * ax
            elif i < ax:
                cmp = -1
            else:
                cmp = 1
            if cmp < 0:
                c += sx
                i += 1
            elif cmp > 0:
                r += sy
                j += 1
            else:  # an exact corner: the open reading ignores the two side cells
                r += sy
                c += sx
                i += 1
                j += 1
            if not _cell_ok(free, r, c):
                return False
        return True

    col.segment_free = segment_free_open
    import mira.planners.graph.kernels as kernels
    import mira.planners.graph.trees as trees
    import mira.planners.mira_prm.placement as placement
    for mod in (kernels, trees, placement):
        mod.segment_free = segment_free_open


def _reserved_accepted() -> None:
    """Pilot-only: after every build, connect the reserved mission poses (the first nodes of
    PRM's and MIRA-PRM's roadmaps) by the accepted rule, leaving every other node as it is."""
    import numpy as np

    import mira.planners.mira_prm.session as session
    import mira.planners.prm as prm
    from mira.planners.graph.roadmap import Roadmap

    original = Roadmap.connect_all

    def connect_all(self, k):
        out = original(self, k)
        n_res = getattr(self, "_pilot_reserved", 0)
        if n_res:
            kk = np.broadcast_to(np.asarray(k, dtype=np.int64), (self.n,))[:n_res]
            cand = np.flatnonzero(self.alive)
            out += self._accepted(np.arange(n_res), kk, cand, np.full(n_res, len(cand)))
        return out

    Roadmap.connect_all = connect_all
    original_add = Roadmap.add_nodes

    def add_nodes(self, cells):
        if self.n == 0:  # the build: reserved poses come first
            self._pilot_reserved = _PILOT_RESERVED[0]
        return original_add(self, cells)

    Roadmap.add_nodes = add_nodes
    unique = prm.unique_poses

    def unique_poses(poses):
        out = unique(poses)
        _PILOT_RESERVED[0] = len(out)
        return out

    prm.unique_poses = unique_poses
    session.unique_poses = unique_poses


_PILOT_RESERVED = [0]


def parse_config(text: str) -> tuple[str, str, dict]:
    label, _, rest = text.partition("=")
    algo, _, ov = rest.partition(":")
    return label, algo, (json.loads(ov) if ov else {})


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("experiment")
    ap.add_argument("configs", nargs="+", help="label=algorithm[:{json overrides}]")
    ap.add_argument("--condition", default=None)
    ap.add_argument("--seeds", type=int, default=12, help="first N seeds of every mission")
    ap.add_argument("--missions", type=int, default=None, help="first N missions")
    ap.add_argument("--collision", choices=["closed", "open"], default="closed")
    ap.add_argument("--reserved-accepted", action="store_true",
                    help="pilot-only: reserved poses get k accepted neighbours at the build")
    ap.add_argument("--manifests-dir", default="/tmp/fid-manifests")
    ap.add_argument("--json", default=None, help="write the per-config summary here")
    args = ap.parse_args(argv)
    if args.collision == "open":
        _open_collision()
    if args.reserved_accepted:
        _reserved_accepted()

    import numpy as np

    from mira.campaign.manifest.load import load_manifest
    from mira.evaluate.mission import planning_call
    from mira.run.one import run_poses
    from mira.validate.validator import validate_mission

    mdir = Path(args.manifests_dir) / args.experiment
    if not mdir.exists():
        mdir = ROOT / "manifests" / args.experiment
    man = load_manifest(mdir)
    missions = sorted({r.mission_id for r in man.runs})
    if args.missions:
        missions = missions[: args.missions]
    keep_m = set(missions)
    rows = []
    for text in args.configs:
        label, algo, ov = parse_config(text)
        base_algo = algo
        runs = [r for r in man.runs if r.algorithm == base_algo and r.seed < args.seeds
                and r.mission_id in keep_m
                and (args.condition is None or r.condition == args.condition)]
        if not runs:
            sys.exit(f"no runs of {base_algo} in {args.experiment} {args.condition}")
        succ, times, checks, edges, added = [], [], [], [], []
        by_mission: dict[str, list[bool]] = {}
        calls = {}
        for run in runs:
            fmap = man.maps[run.map_id]
            poses = run_poses(man.missions[run.mission_id].poses, run)
            overrides = {**run.overrides_dict(), **ov}
            key = (run.map_id, run.node_ceiling, json.dumps(overrides, sort_keys=True))
            if key not in calls:
                calls[key] = planning_call(fmap.grid, algo, profile=run.profile,
                                           overrides=overrides, node_ceiling=run.node_ceiling)
            call = calls[key]
            if len(succ) == 0:  # warm up (numba cache loads, first-call costs) untimed
                call(poses, run.rng(), time.perf_counter() + 60.0)
            t0 = time.perf_counter()
            res = call(poses, run.rng(), t0 + 60.0)
            wall = time.perf_counter() - t0
            ok = bool(res.success)
            if ok and args.collision == "closed":
                ok = validate_mission(fmap.grid, poses,
                                      [leg.waypoints for leg in res.legs]).valid
            succ.append(ok)
            by_mission.setdefault(run.mission_id, []).append(ok)
            times.append(wall)
            c = res.counters
            checks.append(c.collision_checks)
            edges.append(c.edges)
            added.append(c.nodes_added)
        robust = np.mean([all(v) for v in by_mission.values()])
        rows.append(dict(label=label, algorithm=algo, overrides=ov, runs=len(runs),
                         success=100 * float(np.mean(succ)), robust=100 * float(robust),
                         time_ms=1000 * float(np.mean(times)), checks=float(np.mean(checks)),
                         edges=float(np.mean(edges)), added=float(np.mean(added))))
        r = rows[-1]
        print(f"{label:34s} runs {r['runs']:4d}  success {r['success']:6.1f}%  robust "
              f"{r['robust']:6.1f}%  time {r['time_ms']:7.2f} ms  checks {r['checks']:7.0f}  "
              f"edges {r['edges']:6.1f}  added {r['added']:5.1f}", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(dict(experiment=args.experiment,
                                                   condition=args.condition,
                                                   collision=args.collision, rows=rows),
                                              indent=1))


if __name__ == "__main__":
    main()
