# Exp.8 - one-factor sensitivity of MIRA-PRM (spec experiments.md sections 1-2,
# mira_prm.md section 9). 4 factors x 5 levels x 20 missions x 8 seeds = 3,200 records.
title: "Exp.8 Parameter sensitivity"
factor: eps, tau0, mission mass w_m, B_max (5 levels each, one at a time)
runtime: "16 s, 2 jobs"
notes: >
  N0 = 100 [DC] (mira_prm.md section 5); the default is the middle level of each factor
  (eps 0.15, tau0 0.35, w_m 0.54, B_max 80), so the default configuration runs once per factor.
  w_m levels rescale w_g and w_i to keep 24:22 and sum to 1 (weights = [w_g, w_m, w_i]).
protocol:
  deadline_s: 60
  par_factor: 2
  resamples: 10000
maps:
  families:
    bottleneck: [0]
missions:
  patterns: [random]        # [DC]
  n_targets: 8              # [DC]
  per_map: 20
  seed_base: 0
  clearance: 1.5
  min_separation: 6
seeds: 8
algorithms:
  - {name: mira-prm, overrides: {n0_dev: 100}, profile: paper}
conditions:
  - {label: eps=0.05, overrides: {mira-prm: {priors.eps: 0.05}}}
  - {label: eps=0.10, overrides: {mira-prm: {priors.eps: 0.10}}}
  - {label: eps=0.15, overrides: {mira-prm: {priors.eps: 0.15}}}
  - {label: eps=0.25, overrides: {mira-prm: {priors.eps: 0.25}}}
  - {label: eps=0.35, overrides: {mira-prm: {priors.eps: 0.35}}}
  - {label: tau0=0.20, overrides: {mira-prm: {tau0: 0.20}}}
  - {label: tau0=0.275, overrides: {mira-prm: {tau0: 0.275}}}
  - {label: tau0=0.35, overrides: {mira-prm: {tau0: 0.35}}}
  - {label: tau0=0.425, overrides: {mira-prm: {tau0: 0.425}}}
  - {label: tau0=0.50, overrides: {mira-prm: {tau0: 0.50}}}
  - {label: w_m=0.34, overrides: {mira-prm: {priors.weights: [0.344348, 0.34, 0.315652]}}}
  - {label: w_m=0.44, overrides: {mira-prm: {priors.weights: [0.292174, 0.44, 0.267826]}}}
  - {label: w_m=0.54, overrides: {mira-prm: {priors.weights: [0.24, 0.54, 0.22]}}}
  - {label: w_m=0.64, overrides: {mira-prm: {priors.weights: [0.187826, 0.64, 0.172174]}}}
  - {label: w_m=0.74, overrides: {mira-prm: {priors.weights: [0.135652, 0.74, 0.124348]}}}
  - {label: b_max=60, overrides: {mira-prm: {b_max_dev: 60}}}
  - {label: b_max=70, overrides: {mira-prm: {b_max_dev: 70}}}
  - {label: b_max=80, overrides: {mira-prm: {b_max_dev: 80}}}
  - {label: b_max=90, overrides: {mira-prm: {b_max_dev: 90}}}
  - {label: b_max=100, overrides: {mira-prm: {b_max_dev: 100}}}
