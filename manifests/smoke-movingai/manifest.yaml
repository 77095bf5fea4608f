# MIRA frozen manifest, written by `mira freeze`. Do not edit: `mira validate`
# detects any change (manifest_sha256 is the SHA-256 of the text above its line).
format: 1
experiment: smoke-movingai
generator_version: '1'
mira_version: 0.1.0
protocol:
  deadline_s: 60.0
  par_factor: 2.0
  seeds_per_unit: null
  resamples: 500
counts:
  maps: 3
  missions: 6
  run_keys: 132
  expected_records: 132
summary:
  conditions: [ceiling-120, ceiling-40, reference]
  algorithms: [astar, le-hg-prm, mira-prm, prm, prm-star]
  profiles: [anytime, default]
  node_ceilings: [40, 120, null]
  seeds: [0, 1]
files:
  maps.parquet: 740d39ec23b56289775dcc7b30b83f0e3b45eb18a992a61be955e64367551c8c
  missions.parquet: e6fffba908eb241633809d87b945643fc53402d8464d78d7a8e84dffda44c3bb
  runs.parquet: 69c2e5025288db891818c22dc0655384b6f1ae81fa05f70549fc87a1cac59285
manifest_sha256: f769d468424cece374532a9c22285110d4242a5f7a646355091d281c17970ffa
