# MIRA frozen manifest, written by `mira freeze`. Do not edit: `mira validate`
# detects any change (manifest_sha256 is the SHA-256 of the text above its line).
format: 1
experiment: smoke-exp5
generator_version: '1'
mira_version: 0.1.0
protocol:
  deadline_s: 60.0
  par_factor: 2.0
  seeds_per_unit: null
  resamples: 200
counts:
  maps: 1
  missions: 2
  run_keys: 8
  expected_records: 64
summary:
  conditions: [gate-lower]
  algorithms: [mira-prm]
  profiles: [full-rebuild, paper]
  node_ceilings: [null]
  seeds: [0, 1]
files:
  maps.parquet: 0ce45310873eb3c434d875ac5e8e05200a2551fe04a920d80444139a6ddb984f
  missions.parquet: 708b50ffbf1339b714b845f3dc9bdbdf865ab4b023188994a3691926a9de25b2
  runs.parquet: cb451daa3c167e29779a2c89d9a6b63bb94e1debd34d3f62767e80dc174afedb
manifest_sha256: 341798178533d695313a61cb23f6d41ace9f11fda7a21e3c5bfe2ed41811fee2
