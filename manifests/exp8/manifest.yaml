# MIRA frozen manifest, written by `mira freeze`. Do not edit: `mira validate`
# detects any change (manifest_sha256 is the SHA-256 of the text above its line).
format: 1
experiment: exp8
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
  run_keys: 3200
  expected_records: 3200
summary:
  conditions: [b_max=100, b_max=60, b_max=70, b_max=80, b_max=90, eps=0.05, eps=0.10, eps=0.15, eps=0.25,
    eps=0.35, tau0=0.20, tau0=0.275, tau0=0.35, tau0=0.425, tau0=0.50, w_m=0.34, w_m=0.44, w_m=0.54, w_m=0.64,
    w_m=0.74]
  algorithms: [mira-prm]
  profiles: [paper]
  node_ceilings: [null]
  seeds: [0, 1, 2, 3, 4, 5, 6, 7]
files:
  maps.parquet: dc57f183362d9cc719046753512b99bcb5dd803d14aeb511d7b485be6dcdc7e6
  missions.parquet: 2e0139ad6a92c52d95f1c8b6a7fd5c26410459da5416217e7457e52a4b3bf979
  runs.parquet: a7df7356d8f7a4166c4e8f85fa4e3cdd17da38d5da6524f2623bd7964ea12889
manifest_sha256: bb8fcacaf14d9acd826c1227e50cf265e3b8e8844cfa1887aad2d7af3240a69d
