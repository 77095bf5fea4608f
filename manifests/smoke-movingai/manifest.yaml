# MIRA frozen manifest, written by `mira freeze`. Do not edit: `mira validate`
# detects any change (manifest_sha256 is the SHA-256 of the text above its line).
format: 1
experiment: smoke-movingai
generator_version: '1'
mira_version: 0.1.0
protocol:
  deadline_s: 60.0
  par_factor: 2.0
  seeds_per_unit: null
  resamples: 500
counts:
  maps: 3
  missions: 6
  run_keys: 156
  expected_records: 156
summary:
  conditions: [ceiling-120, ceiling-40, reference]
  algorithms: [astar, le-hg-prm, mira-prm, prm, prm-star]
  profiles: [anytime, default, paper]
  node_ceilings: [40, 120, null]
  seeds: [0, 1]
files:
  maps.parquet: e949316d5071b1ffb8e1b4165d02b6c6f22a817b6cb619a577fcce1f79f05510
  missions.parquet: e6fffba908eb241633809d87b945643fc53402d8464d78d7a8e84dffda44c3bb
  runs.parquet: 30ea045546a78f29831ad0b2d89e5483c348eed0208ade8c99fec7a92d86ed2d
manifest_sha256: 9f64814ece3a12cf99ed755228a434e835f632393141ba3e77b27f7de27bfb4f
