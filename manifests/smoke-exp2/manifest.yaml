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
  profiles: [default]
  node_ceilings: [null]
  seeds: [0, 1]
files:
  maps.parquet: dc57f183362d9cc719046753512b99bcb5dd803d14aeb511d7b485be6dcdc7e6
  missions.parquet: 2bc6c1c16b537ef12e149e1f4de88c0c41a46bf63b39df79f3deca71ad863e74
  runs.parquet: 661a1aa81a4f2a97c3209632ac0228fb25d74e85921d281d357fc34f2079886f
manifest_sha256: 2eff7eff1f1b96520f087e56b5fa5aed377c703cc3026bd599598954cbc3d6e1
