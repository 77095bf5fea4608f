# MIRA frozen manifest, written by `mira freeze`. Do not edit: `mira validate`
# detects any change (manifest_sha256 is the SHA-256 of the text above its line).
format: 1
experiment: exp3
generator_version: '1'
mira_version: 0.1.0
protocol:
  deadline_s: 60.0
  par_factor: 2.0
  seeds_per_unit: null
  resamples: 10000
counts:
  maps: 1
  missions: 50
  run_keys: 25200
  expected_records: 25200
summary:
  conditions: [ceiling-100, ceiling-150, ceiling-250, ceiling-40, ceiling-400, ceiling-70]
  algorithms: [hg-prm, le-hg-prm, mira-prm, mission-static, prm, prm-star, structure-prm]
  profiles: [default, paper]
  node_ceilings: [40, 70, 100, 150, 250, 400, null]
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11]
files:
  maps.parquet: dc57f183362d9cc719046753512b99bcb5dd803d14aeb511d7b485be6dcdc7e6
  missions.parquet: 4f79e793762a1d63b269e48ffe47197785b20c51a0bfa1bfe0895c40eb9128f8
  runs.parquet: 59f9ece24b685424121c7b2b7e4eb416989b19f1ac6ee6689d2bafa0d1086917
manifest_sha256: 3c7b8f4fa7fe465edb10c8c2ce5bdf7cdf58dd8f96d8c066efe968fc04d598ba
