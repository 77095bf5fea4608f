# Plug-in planners under the paper's protocol (README "Your own planner"): a Python class
# (examples/python_planner.py, named by file) and an external program over JSON Lines
# (examples/straight_line_planner.py, docs/planner-protocol.md) beside A* and PRM, on the
# Exp.9 core maps and missions. 12 maps x 4 missions x 3 seeds x 5 configurations = 720 run
# keys. The plug-ins' versions (SHA-256 of their files) are part of their run keys: edit one
# and `mira run` asks for `mira freeze plugins` first.
title: "Plug-ins: a Python class and a JSON Lines program beside A* and PRM (Exp.9 core maps)"
factor: algorithm
analysis: compare
runtime: "5 s, 2 jobs"
protocol:
  deadline_s: 60
  par_factor: 2
  seeds_per_unit: 5
  resamples: 2000
maps:
  size: [96, 128]
  families:
    maze: [101, 102, 103, 104]
    rooms: [101, 102, 103, 104]
    random: [101, 102, 103, 104]
missions:
  patterns: [cross-zone, distributed, clustered, random]
  n_targets: 6
  per_map: 1
  seed_base: 0
  clearance: 1.5
  min_separation: 6
seeds: 3
conditions:
  - label: core
    node_ceiling: 120
    algorithms:
      - astar
      - prm
      - {name: direct, entry: "../examples/python_planner.py:DirectPlanner"}
      - {name: direct, entry: "../examples/python_planner.py:DirectPlanner",
         profile: straight-only}
      - {name: straight-line, command: [python3, ../examples/straight_line_planner.py]}
