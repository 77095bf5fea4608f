# MIRA frozen manifest, written by `mira freeze`. Do not edit: `mira validate`
# detects any change (manifest_sha256 is the SHA-256 of the text above its line).
format: 1
experiment: exp4
generator_version: '1'
mira_version: 0.1.0
protocol:
  deadline_s: 60.0
  par_factor: 2.0
  seeds_per_unit: null
  resamples: 10000
counts:
  maps: 1
  missions: 200
  run_keys: 14400
  expected_records: 14400
summary:
  conditions: [alternating, clustered, cross-zone, distributed]
  algorithms: [astar, hg-prm, le-hg-prm, mira-prm, prm, prm-star]
  profiles: [default, paper]
  node_ceilings: [null]
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11]
files:
  maps.parquet: 68b1565abdce06312ef50d009e92c07ba5b1213950b707a421b546ed274de7bc
  missions.parquet: ca2b611631ffca25a209969d52feb4cb31e3706c122f64424f9df2f90c23cba6
  runs.parquet: 9e2f16ff7904ad61206264a22dd3eec07cf0735ea9eec77236645251715c59eb
manifest_sha256: d19b4b062c3004c59421d599a0963654fb40b271ef912323cfd510576c56b603
