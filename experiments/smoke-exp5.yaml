# Smoke test: Exp.5 in miniature (2 missions x 2 seeds x 2 methods = 8 run keys; 8 stages each).
title: "Smoke: Exp.5 local repair in miniature"
factor: closure event
protocol:
  deadline_s: 60
  par_factor: 2
  resamples: 200
maps:
  families:
    gate-closure: [0]
missions:
  patterns: [cross-zone]
  n_targets: 8
  per_map: 2
seeds: 2
algorithms:
  - {name: mira-prm, profile: paper}
  - {name: mira-prm, profile: full-rebuild}
conditions:
  - {label: gate-lower, closure: {event: gate-lower, before_leg: 4}}
