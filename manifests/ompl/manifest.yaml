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
  runs.parquet: 62eb0817e16c0aefec2204d0cfa7b0296eb99115fad9c6667231e8a0816b4434
manifest_sha256: d933b60a5497143a96e986d6b88d8eb64ca1182a1e79fae89b683f0f38fd1a0d
