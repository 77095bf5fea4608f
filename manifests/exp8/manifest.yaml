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
  profiles: [default]
  node_ceilings: [null]
  seeds: [0, 1, 2, 3, 4, 5, 6, 7]
files:
  maps.parquet: dc57f183362d9cc719046753512b99bcb5dd803d14aeb511d7b485be6dcdc7e6
  missions.parquet: 2e0139ad6a92c52d95f1c8b6a7fd5c26410459da5416217e7457e52a4b3bf979
  runs.parquet: a980424b917d4ef126aed0904675770c1f2cc52f649cc5815a73dfa6e8bdd6fa
manifest_sha256: e2f3949e2ad1d5aa49e104c602a5ea3ca854537a8656ac1a81ec884292fe4b8f
