# MIRA frozen manifest, written by `mira freeze`. Do not edit: `mira validate`
# detects any change (manifest_sha256 is the SHA-256 of the text above its line).
format: 1
experiment: smoke-exp2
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
  expected_records: 128
summary:
  conditions: [patrol-n70]
  algorithms: [mira-prm, prm]
  profiles: [default, paper]
  node_ceilings: [null]
  seeds: [0, 1]
files:
  maps.parquet: dc57f183362d9cc719046753512b99bcb5dd803d14aeb511d7b485be6dcdc7e6
  missions.parquet: 2bc6c1c16b537ef12e149e1f4de88c0c41a46bf63b39df79f3deca71ad863e74
  runs.parquet: 2a2870bfa10d0daf622fe60380370571f5e731ac1436c814ab881c0da38d4f4b
manifest_sha256: 3f78040f7ee2e6d15c1f25637d1cee531a17f35d3b9ae2e04dc64af2fc4d5ed6
