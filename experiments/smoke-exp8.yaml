# Smoke test: Exp.8 in miniature (one factor at 2 levels x 2 missions x 1 seed = 4 run keys).
title: "Smoke: Exp.8 sensitivity in miniature"
factor: eps
protocol:
  deadline_s: 60
  par_factor: 2
  resamples: 200
maps:
  families:
    bottleneck: [0]
missions:
  patterns: [random]
  n_targets: 8
  per_map: 2
seeds: 1
algorithms:
  - {name: mira-prm, overrides: {n0_dev: 100}, profile: paper}
conditions:
  - {label: eps=0.05, overrides: {mira-prm: {priors.eps: 0.05}}}
  - {label: eps=0.15, overrides: {mira-prm: {priors.eps: 0.15}}}
