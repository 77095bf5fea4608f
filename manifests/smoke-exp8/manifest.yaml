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
  profiles: [paper]
  node_ceilings: [null]
  seeds: [0]
files:
  maps.parquet: dc57f183362d9cc719046753512b99bcb5dd803d14aeb511d7b485be6dcdc7e6
  missions.parquet: f8eacb4bf761fed2d078bf9ce91872ca262d18ff5bb64cccd7a1ce0f9ca8722b
  runs.parquet: 6617727194d06bc73a3a5dd103c190cfe75685a6b9df5ca2df5f5984bdca8816
manifest_sha256: 483f892f93c9cafc0eaa1f395c4ac4704473d542be55e9bb49fb91f821a9ef57
