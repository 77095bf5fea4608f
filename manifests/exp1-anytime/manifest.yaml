# MIRA frozen manifest, written by `mira freeze`. Do not edit: `mira validate`
# detects any change (manifest_sha256 is the SHA-256 of the text above its line).
format: 1
experiment: exp1-anytime
generator_version: '1'
mira_version: 0.1.0
protocol:
  deadline_s: 60.0
  par_factor: 2.0
  seeds_per_unit: null
  resamples: 10000
counts:
  maps: 3
  missions: 600
  run_keys: 21600
  expected_records: 21600
summary:
  conditions: [targets-2, targets-4, targets-6, targets-8]
  algorithms: [mira-prm, prm-star]
  profiles: [anytime, default, paper]
  node_ceilings: [null]
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11]
files:
  maps.parquet: 3307f9a631b6a94fa827d4fd71759dc3ada7e72590852f4893661ee74a053870
  missions.parquet: 22042cf94047382985bf41587552f7f07e8785a3c8e495283977670d887cbd72
  runs.parquet: 2e0efed5a390d2d603ff31c986836f753dcbf518f718ea5a12e0791b57af9530
manifest_sha256: 449da372655f5cee1cd81d9ef2d994cf8d498a6063c43aa3cce6a442f587e698
