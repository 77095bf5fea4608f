# MIRA frozen manifest, written by `mira freeze`. Do not edit: `mira validate`
# detects any change (manifest_sha256 is the SHA-256 of the text above its line).
format: 1
experiment: exp4-anytime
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
  run_keys: 7200
  expected_records: 7200
summary:
  conditions: [alternating, clustered, cross-zone, distributed]
  algorithms: [mira-prm, prm-star]
  profiles: [anytime, default, paper]
  node_ceilings: [null]
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11]
files:
  maps.parquet: 68b1565abdce06312ef50d009e92c07ba5b1213950b707a421b546ed274de7bc
  missions.parquet: ca2b611631ffca25a209969d52feb4cb31e3706c122f64424f9df2f90c23cba6
  runs.parquet: 2ab9bfad991b8b36d586b086c10b0bf555853219e0f478eee1fdc90a1b9b19a2
manifest_sha256: 71a4c30faac5a6efaa0af1e6e70bcb469b4077f04ae98d414733e17dc732883e
