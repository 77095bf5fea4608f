# MIRA frozen manifest, written by `mira freeze`. Do not edit: `mira validate`
# detects any change (manifest_sha256 is the SHA-256 of the text above its line).
format: 1
experiment: exp6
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
  run_keys: 6000
  expected_records: 6000
summary:
  conditions: [cumulative, leave-one-out]
  algorithms: [cum-structure-inspection, loo-feedback, loo-inspection, loo-mission-flow, loo-structure,
    mira-prm, mission-static, structure-prm, uniform-prm]
  profiles: [paper]
  node_ceilings: [null]
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11]
files:
  maps.parquet: dc57f183362d9cc719046753512b99bcb5dd803d14aeb511d7b485be6dcdc7e6
  missions.parquet: daeabe09328bf2d31e830d01968d101835113811b3219028ed726c845c982924
  runs.parquet: 706eea3285512035ca2b338f2979a7379bae6b5a664f7d69a8d7fef0c61f6d52
manifest_sha256: a6177ef01df9e2127eeb66d9dd3d00fc0f4bc028a37b56b9f669e71394597908
