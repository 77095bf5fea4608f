# MIRA frozen manifest, written by `mira freeze`. Do not edit: `mira validate`
# detects any change (manifest_sha256 is the SHA-256 of the text above its line).
format: 1
experiment: smoke-exp5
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
  expected_records: 64
summary:
  conditions: [gate-lower]
  algorithms: [mira-prm]
  profiles: [default, full-rebuild]
  node_ceilings: [null]
  seeds: [0, 1]
files:
  maps.parquet: 0ce45310873eb3c434d875ac5e8e05200a2551fe04a920d80444139a6ddb984f
  missions.parquet: 708b50ffbf1339b714b845f3dc9bdbdf865ab4b023188994a3691926a9de25b2
  runs.parquet: fc0d7940c7352d0cf19465b38675e27f5b2574faca5ea876f5bef8cf93d12914
manifest_sha256: ef443d0f5fab1982e0b7296f4dbe6aa69f2dbe788c96fc08a5adae962bdddce4
