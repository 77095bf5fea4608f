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
  run_keys: 7600
  expected_records: 7600
summary:
  conditions: [ceiling-1000, ceiling-120, ceiling-400, reference]
  algorithms: [astar, le-hg-prm, mira-prm, prm, prm-star]
  profiles: [anytime, default, paper]
  node_ceilings: [120, 400, 1000, null]
  seeds: [0, 1, 2, 3, 4]
files:
  maps.parquet: 3b6057122b9e0086046f264a1fa31aa5d267fd0a877dd1db9ba6a783f6efa948
  missions.parquet: 88b5f0568b148523646299b8779b7f1f38a841cbcdfb8c6967049f3168806248
  runs.parquet: eb942c2c803b210d8b7c813bf711c2886f621b0bbbf3309b427cb3688aef3b69
manifest_sha256: f06efbbbef1a68329e293dfe8c4b6761b1b403a91638c8c0019cab844d2f748c
