# MIRA frozen manifest, written by `mira freeze`. Do not edit: `mira validate`
# detects any change (manifest_sha256 is the SHA-256 of the text above its line).
format: 1
experiment: exp2
generator_version: '1'
mira_version: 0.1.0
protocol:
  deadline_s: 60.0
  par_factor: 2.0
  seeds_per_unit: null
  resamples: 10000
counts:
  maps: 1
  missions: 12
  run_keys: 576
  expected_records: 27648
summary:
  conditions: [patrol-n70]
  algorithms: [feedback-only, mira-prm, mission-only, prm]
  profiles: [default, paper]
  node_ceilings: [null]
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11]
files:
  maps.parquet: dc57f183362d9cc719046753512b99bcb5dd803d14aeb511d7b485be6dcdc7e6
  missions.parquet: 8e7ebe283c903afc04951a2a9ace85da7f8bd2393f796105fccab6fa9e9d7d2f
  runs.parquet: 47874741e5630722ffa318c14ddcf0a336105011fffc063929be0a2376472426
manifest_sha256: 8a2bd7f8b1be2145c44c792a0256bb0f279c8da59f4def26e4f845c0d957ad06
