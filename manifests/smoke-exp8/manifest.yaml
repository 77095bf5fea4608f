# MIRA frozen manifest, written by `mira freeze`. Do not edit: `mira validate`
# detects any change (manifest_sha256 is the SHA-256 of the text above its line).
format: 1
experiment: smoke-exp8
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
  run_keys: 4
  expected_records: 4
summary:
  conditions: [eps=0.05, eps=0.15]
  algorithms: [mira-prm]
  profiles: [default]
  node_ceilings: [null]
  seeds: [0]
files:
  maps.parquet: dc57f183362d9cc719046753512b99bcb5dd803d14aeb511d7b485be6dcdc7e6
  missions.parquet: f8eacb4bf761fed2d078bf9ce91872ca262d18ff5bb64cccd7a1ce0f9ca8722b
  runs.parquet: 760fcc2b6e6facb508f4181abefcb0d5e1441b7006261b583383d72cffc01b28
manifest_sha256: 671764dd42008a7a13ac8564ca0425bbd9a15efd208010cba85213f2cac10efa
