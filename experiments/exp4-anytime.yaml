# Exp.4 rerun with MIRA-PRM's anytime profile beside the paper's MIRA-PRM and PRM* (issue 10):
# the same map, missions and seeds as exp4.yaml; 4 patterns x 50 missions x 12 seeds x
# 3 algorithms = 7,200 records. `mira analyze` applies the Exp.4 analysis.
title: "Exp.4 rerun: MIRA-PRM anytime beside MIRA-PRM and PRM*"
factor: mission pattern
analysis: exp4
notes: >
  Beyond the paper: the anytime profile (no ceiling: up to 4,000 added nodes, k >= PRM*'s k(n)).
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
  - {name: mira-prm, profile: anytime}
  - prm-star
conditions:
  - {label: clustered, pattern: clustered}
  - {label: distributed, pattern: distributed}
  - {label: cross-zone, pattern: cross-zone}
  - {label: alternating, pattern: alternating}
