# MIRA frozen manifest, written by `mira freeze`. Do not edit: `mira validate`
# detects any change (manifest_sha256 is the SHA-256 of the text above its line).
format: 1
experiment: exp1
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
  run_keys: 50400
  expected_records: 50400
summary:
  conditions: [targets-2, targets-4, targets-6, targets-8]
  algorithms: [astar, hg-prm, le-hg-prm, mira-prm, prm, prm-rebuild, prm-star]
  profiles: [default, paper]
  node_ceilings: [null]
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11]
files:
  maps.parquet: 3307f9a631b6a94fa827d4fd71759dc3ada7e72590852f4893661ee74a053870
  missions.parquet: 22042cf94047382985bf41587552f7f07e8785a3c8e495283977670d887cbd72
  runs.parquet: ccdd241944a0fcdb460086f300c2e39550f9609cce675fb1ab4d09535da63ebe
manifest_sha256: 7376c1ca796e3efab44a7429685ce7f323b55b5ef1ee57a4268749d532e35b44
