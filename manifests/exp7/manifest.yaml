# MIRA frozen manifest, written by `mira freeze`. Do not edit: `mira validate`
# detects any change (manifest_sha256 is the SHA-256 of the text above its line).
format: 1
experiment: exp7
generator_version: '1'
mira_version: 0.1.0
protocol:
  deadline_s: 60.0
  par_factor: 2.0
  seeds_per_unit: null
  resamples: 10000
counts:
  maps: 3
  missions: 90
  run_keys: 7920
  expected_records: 7920
summary:
  conditions: [cross-family]
  algorithms: [astar, hg-prm, iapf, le-hg-prm, mira-prm, mmd-rrt, prm, prm-rebuild, prm-star, rrt, rrt-star]
  profiles: [default, paper]
  node_ceilings: [null]
  seeds: [0, 1, 2, 3, 4, 5, 6, 7]
files:
  maps.parquet: 3307f9a631b6a94fa827d4fd71759dc3ada7e72590852f4893661ee74a053870
  missions.parquet: 424930217ecadcb33f801ecb78769ad7061b813805e63e14896580c2b13742c7
  runs.parquet: c9ca19bebbd0960e96dcd79c6423b3931ea25ca4b8f69c8dbecbe705ebeec00c
manifest_sha256: 7f166974ea61e97b656e10136a0b24ad034a85f1492ef40fd50d8b51804ce4a7
