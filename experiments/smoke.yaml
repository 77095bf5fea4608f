# Smoke test: Exp.9's design in miniature (4 maps x 2 missions x 2 seeds x 4 algorithms = 64).
title: "Smoke: Exp.9 in miniature"
factor: algorithm
protocol:
  deadline_s: 60
  par_factor: 2
  seeds_per_unit: 5
  resamples: 200
maps:
  families:
    maze: [101]
    rooms: [101, 102]
    random: [101]
missions:
  patterns: [cross-zone, random]
  n_targets: 6
  per_map: 1
  seed_base: 0
seeds: 2
conditions:
  - label: core
    node_ceiling: 120
    algorithms:
      - {name: mira-prm, profile: paper}
      - prm
      - prm-star
      - {name: le-hg-prm, profile: frozen}
