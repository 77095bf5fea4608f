# Exp.3 - resident-node budget (spec experiments.md sections 1-2).
# 6 ceilings x 50 missions x 12 seeds x 7 algorithms = 25,200 records.
title: "Exp.3 Resident-node budget"
factor: resident-node ceiling N_max
notes: >
  The ceiling binds MIRA-PRM, PRM, PRM*, Mission-static and Structure-PRM; HG-PRM and LE-HG-PRM
  are ceiling-exempt [P] (their records carry the ceiling label with node_ceiling null).
runtime: "3.5 min, 2 jobs"
protocol:
  deadline_s: 60
  par_factor: 2
  resamples: 10000
maps:
  families:
    bottleneck: [0]
missions:
  patterns: [random]        # [DC]
  n_targets: 8
  per_map: 50
  seed_base: 0
  clearance: 1.5
  min_separation: 6
seeds: 12
algorithms:
  - {name: mira-prm, profile: paper}
  - prm
  - prm-star
  - {name: mission-static, profile: paper}
  - {name: structure-prm, profile: paper}
  - hg-prm
  - le-hg-prm
conditions:
  - {label: ceiling-40, node_ceiling: 40}
  - {label: ceiling-70, node_ceiling: 70}
  - {label: ceiling-100, node_ceiling: 100}
  - {label: ceiling-150, node_ceiling: 150}
  - {label: ceiling-250, node_ceiling: 250}
  - {label: ceiling-400, node_ceiling: 400}
