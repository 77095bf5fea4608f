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
  runs.parquet: 435e2ef2be69e60de301673526af06c6dddd9f039317bee728cbe8ab0db80cbb
manifest_sha256: 4cae6c6eb7aeb50224ea8ad7d65828241d94df5560005f2df0de0eb1fee5d3ca
