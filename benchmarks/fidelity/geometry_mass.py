"""Where the geometry prior puts its mass (docs/fidelity.md F3) and whether guides are empty (F4).

    .venv/bin/python benchmarks/fidelity/geometry_mass.py

For the development bottleneck map and one map of each Exp.9 family, under the spec's first
reading (lam = 0.25, narrowness-weighted band) and the adopted one (lam = 1, the band), and
two band offsets: the share of p_g on cells touching an obstacle (C <= 1.5), on the
bottleneck's gate (the 10-row opening in the wall with 5 columns either side), and in the
paper's raised-connectivity bands (g > 0.80: k = 8; 0.55 < g <= 0.80: k = 6). Uniform
sampling's shares are the reference. Then the number of empty guides over every mission of
Exp.2/3/6 (an empty guide = an infeasible leg: no mission-flow mass, no diagnosis samples).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from mira.campaign.manifest.load import load_manifest
from mira.planners.mira_prm.fields import edt_sq
from mira.planners.mira_prm.guides import mission_guides
from mira.planners.mira_prm.priors import PriorConfig, geometry_field

MDIR = Path(sys.argv[1] if len(sys.argv) > 1 else "/tmp/fid-manifests")
READINGS = [("lam 0.25 (spec's first)", {"lam": 0.25}), ("lam 1 (adopted)", {"lam": 1.0}),
            ("lam 0.25, d0 4", {"lam": 0.25, "d0": 4.0}), ("lam 1, d0 4", {"lam": 1.0,
                                                                           "d0": 4.0})]


def shares(grid, mass):
    free, clear = grid.free, grid.clearance
    m = np.where(free, mass, 0.0)
    m = m / m.sum()
    gate = np.zeros_like(free)
    gate[42:56, 58:70] = True
    return m[(clear <= 1.5) & free].sum(), m[gate].sum()


def main() -> None:
    maps = [("bottleneck", load_manifest(MDIR / "exp3").maps["bottleneck-s0"].grid)]
    exp9 = load_manifest(MDIR / "exp9")
    for fam in ("maze", "rooms", "random"):
        mid = sorted(m for m in exp9.maps if m.startswith(fam))[0]
        maps.append((mid, exp9.maps[mid].grid))
    print("| map | field | p mass at C <= 1.5 | on the bottleneck gate | in g > 0.80 (k 8) |"
          " in 0.55 < g <= 0.80 (k 6) |")
    print("|---|---|---|---|---|---|")
    for name, grid in maps:
        wall, gate = shares(grid, grid.free.astype(float))
        gate_txt = f"{gate:.3f}" if name == "bottleneck" else "-"
        print(f"| {name} | uniform | {wall:.2f} | {gate_txt} | - | - |")
        for label, kw in READINGS:
            g = geometry_field(grid, PriorConfig(**kw))
            wall, gate = shares(grid, g)
            m = g / g.sum()
            hi, mid = m[g > 0.8].sum(), m[(g > 0.55) & (g <= 0.8)].sum()
            gate_txt = f"{gate:.3f}" if name == "bottleneck" else "-"
            print(f"| {name} | {label} | {wall:.2f} | {gate_txt} | {hi:.2f} | {mid:.2f} |")
    print()
    for exp in ("exp2", "exp3", "exp6"):
        man = load_manifest(MDIR / exp)
        empty = legs = 0
        for mission in man.missions.values():
            grid = man.maps[mission.map_id].grid
            guides = mission_guides(grid, mission.poses, 2, edt_sq(grid.free))
            legs += len(guides)
            empty += sum(not g.feasible for g in guides)
        print(f"{exp}: {legs} legs over {len(man.missions)} missions, {empty} empty guides")


if __name__ == "__main__":
    main()
