# Smoke test: Exp.2 in miniature (1 map x 2 missions x 2 seeds x 2 algorithms = 8 run keys;
# a 2-epoch patrol over 8 poses: 16 records per key).
title: "Smoke: Exp.2 repeated queries in miniature"
factor: query index
protocol:
  deadline_s: 60
  par_factor: 2
  resamples: 200
maps:
  families:
    bottleneck: [0]
missions:
  patterns: [distributed]
  n_targets: 7
  per_map: 2
seeds: 2
sequence:
  kind: patrol
  epochs: 2
algorithms:
  - {name: mira-prm, overrides: {n0_dev: 70}, profile: paper}
  - {name: prm, overrides: {n_nodes: 70}}
conditions:
  - label: patrol-n70
