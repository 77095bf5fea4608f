# Exp.1 - scaling with the number of ordered targets (spec experiments.md sections 1-2).
# 3 maps x 4 target counts x 50 missions x 12 seeds x 7 algorithms = 50,400 records.
title: "Exp.1 Scaling with target count"
factor: target count
runtime: "6.1 min, 2 jobs"
notes: >
  No resident-node ceiling: MIRA-PRM starts from N0 = 420 with B_max = 80, PRM/PRM* use 420
  nodes. HG-PRM and A* are the two algorithms the paper does not name [INF].
protocol:
  deadline_s: 60
  par_factor: 2
  resamples: 10000          # paired mission bootstrap (development campaigns)
maps:
  size: [96, 128]
  families:
    regular: [0]
    cross-zone: [0]
    bottleneck: [0]
missions:
  patterns: [random]        # [DC]
  n_targets: [2, 4, 6, 8]
  per_map: 50               # per map, pattern and target count
  seed_base: 0
  clearance: 1.5
  min_separation: 6
seeds: 12                   # planner seeds 0..11
algorithms:
  - {name: mira-prm, profile: paper}
  - prm
  - prm-star
  - prm-rebuild
  - hg-prm
  - le-hg-prm
  - astar
conditions:
  - {label: targets-2, n_targets: 2}
  - {label: targets-4, n_targets: 4}
  - {label: targets-6, n_targets: 6}
  - {label: targets-8, n_targets: 8}
