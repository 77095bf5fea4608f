# Exp.2 - repeated queries on one persistent roadmap (spec experiments.md sections 1-2).
# 12 missions x 12 seeds x 4 variants = 576 run keys; each writes 6 epochs x 8 queries = 48
# per-query records: 27,648 records.
title: "Exp.2 Repeated queries (closed patrol, 6 epochs x 8 queries)"
factor: query index (1..48, within each run)
runtime: "8 s, 2 jobs"
notes: >
  [DC] A mission of 7 targets gives 8 poses (q0 included); epoch e runs the legs
  (p_j, p_(j+1) mod 8), j = 0..7, and the roadmap persists over all 48 queries. N0 = n = 70 for
  all four variants (mira_prm.md section 5): with 420 nodes a uniform PRM would connect nearly
  every mission. The 2x2 of priors x feedback: PRM, Feedback-only, Mission-only, MIRA-PRM.
protocol:
  deadline_s: 60
  par_factor: 2
  resamples: 10000
maps:
  families:
    bottleneck: [0]
missions:
  patterns: [distributed]   # [DC] poses spread over the map, as in a patrol
  n_targets: 7              # 8 patrol poses
  per_map: 12
  seed_base: 0
  clearance: 1.5
  min_separation: 6
seeds: 12
sequence:
  kind: patrol
  epochs: 6
algorithms:
  - {name: mira-prm, overrides: {n0_dev: 70}, profile: paper}
  - {name: feedback-only, overrides: {n0_dev: 70}, profile: paper}
  - {name: mission-only, overrides: {n0_dev: 70}, profile: paper}
  - {name: prm, overrides: {n_nodes: 70}}
conditions:
  - label: patrol-n70
