# Exp.1 rerun with MIRA-PRM's anytime profile beside the paper's MIRA-PRM and PRM* (issue 10):
# the same maps, missions and seeds as exp1.yaml; 3 maps x 4 target counts x 50 missions x
# 12 seeds x 3 algorithms = 21,600 records. `mira analyze` applies the Exp.1 analysis.
title: "Exp.1 rerun: MIRA-PRM anytime beside MIRA-PRM and PRM*"
factor: target count
analysis: exp1
notes: >
  Beyond the paper. No resident-node ceiling: MIRA-PRM starts from N0 = 420 with B_max = 80;
  the anytime profile may add up to 4,000 nodes and connects with k >= PRM*'s k(n); PRM* uses
  420 nodes.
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
  - {name: mira-prm, profile: anytime}
  - prm-star
conditions:
  - {label: targets-2, n_targets: 2}
  - {label: targets-4, n_targets: 4}
  - {label: targets-6, n_targets: 6}
  - {label: targets-8, n_targets: 8}
