# MIRA frozen manifest, written by `mira freeze`. Do not edit: `mira validate`
# detects any change (manifest_sha256 is the SHA-256 of the text above its line).
format: 1
experiment: ompl
generator_version: '1'
mira_version: 0.1.0
protocol:
  deadline_s: 60.0
  par_factor: 2.0
  seeds_per_unit: null
  resamples: 20000
counts:
  maps: 12
  missions: 48
  run_keys: 1296
  expected_records: 1296
summary:
  conditions: [core]
  algorithms: [ompl-bit-star, ompl-prm, ompl-prm-star, ompl-rrt-connect, ompl-rrt-star, prm, prm-star,
    rrt, rrt-star]
  profiles: [default]
  node_ceilings: [120, null]
  seeds: [0, 1, 2]
files:
  maps.parquet: 0a668a53cd9e02ec52a71f13921ce35eeb46f8572b13a4a2e720c8cb05e4bb2b
  missions.parquet: 14977ed6e8ecf99d31f53fbeb0bb967428c4731118ade30284d2684c09d84b36
  runs.parquet: c90cc006a9524e9032b3f14343497fc4621da2b9cfab4810b853d1e6455ba010
manifest_sha256: 3edda6af9819340cf869de17f568b33d252b931203c538fb0b6d316eab5632ad
