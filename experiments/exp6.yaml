# Exp.6 - ablation (spec experiments.md sections 1-2, mira_prm.md section 9).
# 50 missions x 12 seeds x 10 labelled configuration rows = 6,000 records.
title: "Exp.6 Ablation (cumulative and leave-one-out)"
factor: configuration
runtime: "29 s, 2 jobs"
notes: >
  10 labelled rows [DC]: 5 cumulative (Uniform -> +structure -> +inspection -> +mission flow ->
  full) and 5 leave-one-out (the full model repeated as the reference, then minus structure,
  mission flow, inspection, feedback). "+S+I+M" (mission-static) and "-feedback" are the same
  configuration; deduplicate only in the analysis.
protocol:
  deadline_s: 60
  par_factor: 2
  resamples: 10000
maps:
  families:
    bottleneck: [0]
missions:
  patterns: [random]        # [DC]
  n_targets: 9              # "nine-target" missions
  per_map: 50
  seed_base: 0
  clearance: 1.5
  min_separation: 6
seeds: 12
conditions:
  - label: cumulative
    algorithms:
      - {name: uniform-prm, profile: paper}
      - {name: structure-prm, profile: paper}
      - {name: cum-structure-inspection, profile: paper}
      - {name: mission-static, profile: paper}
      - {name: mira-prm, profile: paper}
  - label: leave-one-out
    algorithms:
      - {name: mira-prm, profile: paper}                # the LOO reference
      - {name: loo-structure, profile: paper}
      - {name: loo-mission-flow, profile: paper}
      - {name: loo-inspection, profile: paper}
      - {name: loo-feedback, profile: paper}
