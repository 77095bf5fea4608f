# Exp.5 - local repair after a gate closure (spec experiments.md sections 1-2).
# 3 closures x 20 missions x 8 seeds x 2 methods = 960 run keys; each writes 8 per-stage
# records: 7,680 records.
title: "Exp.5 Local repair vs full rebuild"
factor: closure event
runtime: "9 s, 2 jobs"
notes: >
  The closure is applied before stage 5 (before_leg 4, 0-based): stages 1-4 before the change,
  5-8 after; the event leg is stage 5. Method = profile: paper (local repair) or full-rebuild.
protocol:
  deadline_s: 60
  par_factor: 2
  resamples: 10000
maps:
  families:
    gate-closure: [0]
missions:
  patterns: [cross-zone]    # [DC] every leg crosses between the two zones
  n_targets: 8
  per_map: 20
  seed_base: 0
  clearance: 1.5
  min_separation: 6
seeds: 8
algorithms:
  - {name: mira-prm, profile: paper}        # local repair
  - {name: mira-prm, profile: full-rebuild}
conditions:
  - {label: gate-lower, closure: {event: gate-lower, before_leg: 4}}
  - {label: gate-upper, closure: {event: gate-upper, before_leg: 4}}
  - {label: pcs-aisle, closure: {event: pcs-aisle, before_leg: 4}}
