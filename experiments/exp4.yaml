# Exp.4 - target distribution (spec experiments.md sections 1-2).
# 4 patterns x 50 missions x 12 seeds x 6 algorithms = 14,400 records.
title: "Exp.4 Target distribution"
factor: mission pattern
runtime: "2.0 min, 2 jobs"
protocol:
  deadline_s: 60
  par_factor: 2
  resamples: 10000
maps:
  families:
    cross-zone: [0]
missions:
  patterns: [clustered, distributed, cross-zone, alternating]
  n_targets: 8              # [DC]
  per_map: 50               # per pattern
  seed_base: 0
  clearance: 1.5
  min_separation: 6
seeds: 12
algorithms:
  - {name: mira-prm, profile: paper}
  - prm
  - prm-star
  - hg-prm
  - le-hg-prm
  - astar
conditions:
  - {label: clustered, pattern: clustered}
  - {label: distributed, pattern: distributed}
  - {label: cross-zone, pattern: cross-zone}
  - {label: alternating, pattern: alternating}
