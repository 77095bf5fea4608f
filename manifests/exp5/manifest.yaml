# MIRA frozen manifest, written by `mira freeze`. Do not edit: `mira validate`
# detects any change (manifest_sha256 is the SHA-256 of the text above its line).
format: 1
experiment: exp5
generator_version: '1'
mira_version: 0.1.0
protocol:
  deadline_s: 60.0
  par_factor: 2.0
  seeds_per_unit: null
  resamples: 10000
counts:
  maps: 1
  missions: 20
  run_keys: 960
  expected_records: 7680
summary:
  conditions: [gate-lower, gate-upper, pcs-aisle]
  algorithms: [mira-prm]
  profiles: [full-rebuild, paper]
  node_ceilings: [null]
  seeds: [0, 1, 2, 3, 4, 5, 6, 7]
files:
  maps.parquet: 0ce45310873eb3c434d875ac5e8e05200a2551fe04a920d80444139a6ddb984f
  missions.parquet: 2c87684f98a5c67438f47545c2afd7fa28b3a81d441921734e9cca27a1e4a42e
  runs.parquet: 9236dff9c1a5be18bf2a0a4db7cbfc992c78d18573f13534c78598c23cc6d476
manifest_sha256: bae3ad0f54f29b0f7d1feb64d3b23aa24a689ee9474f158b2664898ca06011db
