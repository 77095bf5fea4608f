# MIRA frozen manifest, written by `mira freeze`. Do not edit: `mira validate`
# detects any change (manifest_sha256 is the SHA-256 of the text above its line).
format: 1
experiment: smoke
generator_version: '1'
mira_version: 0.1.0
protocol:
  deadline_s: 60.0
  par_factor: 2.0
  seeds_per_unit: 5
  resamples: 200
counts:
  maps: 4
  missions: 8
  run_keys: 64
  expected_records: 64
summary:
  conditions: [core]
  algorithms: [le-hg-prm, mira-prm, prm, prm-star]
  profiles: [default, frozen, paper]
  node_ceilings: [120, null]
  seeds: [0, 1]
files:
  maps.parquet: 2a6e3c3602df66133337b16e7e6b9c6f06a768aacc0d5f4f418bceb1db258a94
  missions.parquet: 2144cb8b1f62847ec231b8078d3da641612532eeda7fe7216dc7b3664233437a
  runs.parquet: 518911018794f1ad642e9c4f5baf90b4ed81ddad821846d56fd536c50e3c4f29
manifest_sha256: 3a51547ef445a8f1a7557565ca7239c2025786adf000bf64a706489c50980fb9
