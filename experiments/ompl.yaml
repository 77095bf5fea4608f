# OMPL's planners beside ours under the Exp.9 protocol (issue 14; docs/ompl.md).
# 12 maps x 4 missions x 3 seeds x 9 algorithms = 1,296 run keys, one condition.
# Maps and missions are exp9.yaml's core, verbatim.
#
# Matching (docs/ompl.md, "Node-matched and time-matched"):
#   node-matched, ceiling 120: prm, prm-star (120 roadmap nodes, poses included) and
#     ompl-prm, ompl-prm-star (at most 120 OMPL milestones, counting the start and goal
#     milestones OMPL adds per leg: 108 sampled + 12 pose milestones for 6 legs).
#   time-matched, ceiling-exempt (node_ceiling null in their records): the tree planners.
#     rrt (ours, <= 5000 iterations per leg, first solution) vs ompl-rrt-connect (first
#     solution, <= 1 s per leg); rrt-star (ours, 8000 iterations per leg: mean 87 ms per
#     6-leg mission in this campaign on 2 jobs, about 15 ms per leg, since its nearest and
#     near-set queries search the tree's cell grid) vs ompl-rrt-star and ompl-bit-star, which
#     optimise for time_per_leg_s = 0.015 s per leg (their default is 0.05).
title: "OMPL planners vs ours on the Exp.9 core (maze, rooms, random)"
factor: planner implementation (ours vs OMPL 2.0.1), node-matched roadmaps, time-matched trees
notes: >
  The OMPL planners are the entry-point plug-ins of mira.planners.ompl_adapter (the `ompl`
  extra): OMPL's own sampling, connection and search, with MIRA's cells, exact segment test,
  common shortcut and independent validator. OMPL PRM and PRM* keep one roadmap per mission
  (clearQuery between legs); the trees are rebuilt per leg. Analysis compare: Table S1-style
  success, robust success, mean time and A*-reference ratio per algorithm, and the same with
  topology-stratified map-cluster bootstrap 95% CIs.
runtime: "2 min, 2 jobs"
analysis: compare
protocol:
  deadline_s: 60
  par_factor: 2
  resamples: 20000
maps:
  size: [96, 128]
  families:
    maze: [101, 102, 103, 104]
    rooms: [101, 102, 103, 104]
    random: [101, 102, 103, 104]
missions:
  patterns: [cross-zone, distributed, clustered, random]
  n_targets: 6
  per_map: 1                # one mission per map and pattern: 48 units
  seed_base: 0
  clearance: 1.5
  min_separation: 6
seeds: 3
conditions:
  - label: core
    node_ceiling: 120       # binds prm, prm-star, ompl-prm, ompl-prm-star; the trees: null
    algorithms:
      - prm                 # node-matched pair: prm / ompl-prm
      - ompl-prm
      - prm-star            # node-matched pair: prm-star / ompl-prm-star
      - ompl-prm-star
      - rrt                 # time-matched (first solution): rrt / ompl-rrt-connect
      - ompl-rrt-connect
      - rrt-star            # time-matched (optimising): rrt-star / ompl-rrt-star, ompl-bit-star
      - {name: ompl-rrt-star, overrides: {time_per_leg_s: 0.015}}
      - {name: ompl-bit-star, overrides: {time_per_leg_s: 0.015}}
