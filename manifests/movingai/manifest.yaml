# MIRA frozen manifest, written by `mira freeze`. Do not edit: `mira validate`
# detects any change (manifest_sha256 is the SHA-256 of the text above its line).
format: 1
experiment: movingai
generator_version: '1'
mira_version: 0.1.0
protocol:
  deadline_s: 60.0
  par_factor: 2.0
  seeds_per_unit: null
  resamples: 20000
counts:
  maps: 20
  missions: 80
  run_keys: 6400
  expected_records: 6400
summary:
  conditions: [ceiling-1000, ceiling-120, ceiling-400, reference]
  algorithms: [astar, le-hg-prm, mira-prm, prm, prm-star]
  profiles: [anytime, default]
  node_ceilings: [120, 400, 1000, null]
  seeds: [0, 1, 2, 3, 4]
files:
  maps.parquet: 4ce5587ab08fb0f10108277caf57f642894cd8b4903738d62a7ee6960cef6a73
  missions.parquet: 88b5f0568b148523646299b8779b7f1f38a841cbcdfb8c6967049f3168806248
  runs.parquet: b9993e897800e4ac12a7db3f652a1edbe6f5b185fe8f0efb5cb6ae57be3aff8a
manifest_sha256: 4dfc105b871a48939179cec0d77c4856aa2e4291ec029b837090dc8f2d5e2de6
