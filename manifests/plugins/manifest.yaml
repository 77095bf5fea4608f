# MIRA frozen manifest, written by `mira freeze`. Do not edit: `mira validate`
# detects any change (manifest_sha256 is the SHA-256 of the text above its line).
format: 1
experiment: plugins
generator_version: '1'
mira_version: 0.1.0
protocol:
  deadline_s: 60.0
  par_factor: 2.0
  seeds_per_unit: 5
  resamples: 2000
counts:
  maps: 12
  missions: 48
  run_keys: 720
  expected_records: 720
summary:
  conditions: [core]
  algorithms: [astar, direct, prm, straight-line]
  profiles: [default, straight-only]
  node_ceilings: [120, null]
  seeds: [0, 1, 2]
files:
  maps.parquet: 0a668a53cd9e02ec52a71f13921ce35eeb46f8572b13a4a2e720c8cb05e4bb2b
  missions.parquet: 14977ed6e8ecf99d31f53fbeb0bb967428c4731118ade30284d2684c09d84b36
  runs.parquet: e127ce1edf19f8b91cfb99919ac940ec2d712457c5766d5c84e009d3a620a036
manifest_sha256: d771e7cddfda36c7e23bfad4a8ac6b7bdbbce743d55535d4d88bbb46ece8b8c2
