"""`make run` for now: every map family, a demo mission on each, planned with A*, verified, drawn.

Each step uses the same library calls as the CLI commands printed beside it, and the paths
are re-read from disk and re-validated exactly as `mira verify` would.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mira.errors import InputError
from mira.evaluate.mission import evaluate_mission
from mira.grid.families import FAMILIES, generate_map
from mira.grid.map_files import load_grid, save_closures, save_grid
from mira.grid.missions import format_poses, generate_mission
from mira.plotting import plot_map
from mira.util.seeding import rng_for
from mira.validate.paths_file import read_paths_file, write_paths_file
from mira.validate.validator import validate_mission
from mira.warmup import warm_up

PATTERN_FOR = {"cross-zone": "cross-zone", "maze": "distributed", "rooms": "distributed",
               "bottleneck": "cross-zone", "gate-closure": "cross-zone"}


def run_demo(out: Path, seed: int = 0, targets: int = 6) -> list[dict]:
    """Generate, plan, verify and draw one mission per family; returns one summary row each."""
    warm_up()
    rows = []
    for family in FAMILIES:
        gm = generate_map(family, seed)
        map_file = out / "maps" / f"{family}-s{seed}.map"
        save_grid(gm.grid, map_file)
        if gm.closures:
            save_closures(gm.closures, map_file)
        grid = load_grid(map_file)
        pattern = PATTERN_FOR.get(family, "random")
        mission = generate_mission(grid, pattern, targets, seed, keep_out=gm.keep_out)
        ev = evaluate_mission(grid, mission.poses, "astar", rng_for("demo", family, seed))
        paths_file = out / "paths" / f"{family}-astar.json"
        write_paths_file(paths_file, mission.poses, ev.legs_waypoints(), algorithm="astar")
        back = read_paths_file(paths_file)
        verdict = validate_mission(grid, back.poses, back.legs)
        png = out / "figures" / f"{family}-astar.png"
        plot_map(grid, png, poses=mission.poses, legs=back.legs, closures=gm.closures,
                 title=f"{family} (seed {seed}), {pattern} mission, A*")
        rows.append({
            "family": family, "free_pct": 100 * grid.free_fraction, "pattern": pattern,
            "legs": f"{ev.result.legs_completed}/{mission.n_targets}",
            "length": ev.path_length, "ms": 1e3 * ev.wall_time_s,
            "valid": verdict.valid, "poses": format_poses(mission.poses), "png": str(png),
        })
    return rows


def main(argv: list[str] | None = None) -> int:
    """Run the demo and print what it did."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", type=Path, default=Path("results/demo"))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--targets", type=int, default=6)
    args = ap.parse_args(argv)
    try:
        rows = run_demo(args.out, args.seed, args.targets)
    except InputError as exc:
        print(f"mira: error: {exc}", file=sys.stderr)
        return 2
    print(f"{'family':13s} {'free%':>6s} {'pattern':12s} {'legs':>5s} {'length':>8s} "
          f"{'ms':>6s}  verify")
    for r in rows:
        print(f"{r['family']:13s} {r['free_pct']:6.1f} {r['pattern']:12s} {r['legs']:>5s} "
              f"{r['length']:8.1f} {r['ms']:6.2f}  {'valid' if r['valid'] else 'INVALID'}")
    print(f"\nmaps, paths and figures in {args.out}/ (e.g. {rows[0]['png']})")
    print("the same by hand, for one family:")
    fam = rows[1]
    mfile = args.out / "maps" / f"{fam['family']}-s{args.seed}.map"
    print(f"  mira maps generate {fam['family']} --seed {args.seed} --out {mfile}")
    print(f"  mira missions generate {mfile} --pattern {fam['pattern']} --targets "
          f"{args.targets} --seed {args.seed}")
    print(f"  mira plan {mfile} --poses '{fam['poses']}' --algorithm astar --out paths.json "
          f"--plot route.png")
    print(f"  mira verify {mfile} paths.json")
    return 0 if all(r["valid"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
