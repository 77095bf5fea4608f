# Exp.7 - cross-family comparison (spec experiments.md sections 1-2, Table S1).
# 3 maps x 30 missions x 8 seeds x 11 algorithms = 7,920 records.
title: "Exp.7 Cross-family comparison"
factor: planner family (profiles, not matched)
runtime: "1.7 min, 2 jobs"
protocol:
  deadline_s: 60
  par_factor: 2
  resamples: 10000
maps:
  families:
    regular: [0]
    cross-zone: [0]
    bottleneck: [0]
missions:
  patterns: [random]        # [DC]
  n_targets: 8
  per_map: 30
  seed_base: 0
  clearance: 1.5
  min_separation: 6
seeds: 8
algorithms:
  - {name: mira-prm, profile: paper}
  - astar
  - prm
  - prm-star
  - prm-rebuild
  - hg-prm
  - le-hg-prm
  - rrt
  - rrt-star
  - mmd-rrt
  - iapf
conditions:
  - label: cross-family
