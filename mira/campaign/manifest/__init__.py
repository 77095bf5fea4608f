"""Frozen manifests: a `Design` materialised into hashed Parquet tables plus `manifest.yaml`.

A manifest directory holds (spec DESIGN.md, "Frozen manifest"):

- `maps.parquet`: one row per map: map_id, family, seed, height, width, resolution,
  `free_bits` (`np.packbits` of the row-major free mask), `digest` (`OccupancyGrid.digest`),
  `closures` (JSON `{"event": [[r, c], ...]}`) and `spec` (the MapSpec as canonical JSON).
- `missions.parquet`: one row per mission: mission_id, map_id, pattern, n_targets, seed,
  clearance, min_separation and `poses` (list<list<int32>>, q0 first); a manifest whose
  missions come from scenario files adds `bucket`, `optimum` and `source` (`<scen>:<line>`).
- `runs.parquet`: one row per RunSpec: run_key plus every RunSpec field.
- `manifest.yaml`, written last: experiment, generator and mira versions, protocol, counts, a
  summary of the run table, `files: {name: sha256}` and, on its last line, `manifest_sha256`
  (the SHA-256 of all text above that line), so any edit of any file is detected.

Parquet is written with explicit schemas, zstd, no pandas metadata and no timestamps, so
freezing the same design twice gives byte-identical files. Every file is written atomically,
`manifest.yaml` after the tables: a directory without it is "not frozen".

Modules: `layout` (versions, file names, problem kinds, Arrow schemas, the public types),
`encode` (tables, Parquet bytes, manifest.yaml text, hashes), `read` (reading, verifying and
decoding a directory), `content_checks` (the content checks), `load` (`load_manifest`,
`check_manifest`), `freeze`, `deep` (`deep_problems`: every map and mission rebuilt from its
spec and compared, for `mira validate --deep`) and `export` (`export_maps`). This package
re-exports their public names.

Imports `mira.grid`, `mira.util`, `mira.errors` and `mira.campaign.spec` only.
"""

from mira.campaign.manifest.deep import deep_problems
from mira.campaign.manifest.export import export_maps
from mira.campaign.manifest.freezing import freeze
from mira.campaign.manifest.layout import (
    COMPRESSION,
    COMPRESSION_LEVEL,
    COUNT,
    DESIGN,
    DUPLICATE,
    ERROR,
    FORMAT_VERSION,
    GENERATOR,
    GENERATOR_VERSION,
    GRID_DIGEST,
    HASH_MISMATCH,
    MALFORMED,
    MANIFEST_FILE,
    MAPS_FILE,
    MAPS_SCHEMA,
    MISSING_FILE,
    MISSIONS_FILE,
    MISSIONS_SCHEMA,
    NOT_FROZEN,
    NULLABLE,
    POSE_BOUNDS,
    POSE_CLOSURE,
    POSE_COUNT,
    POSE_OBSTACLE,
    POSE_UNREACHABLE,
    REGENERATED,
    RUN_FIELDS,
    RUN_KEY,
    RUNS_FILE,
    RUNS_SCHEMA,
    RUNS_SCHEMA_WITH_PLUGIN,
    SCHEMA,
    SCHEMAS,
    SEEDS,
    SELF_HASH_KEY,
    TABLE_FILES,
    UNIT_FIELDS,
    UNKNOWN_REF,
    WARNING,
    FrozenMap,
    FrozenMission,
    Manifest,
    Problem,
)
from mira.campaign.manifest.load import check_manifest, load_manifest

__all__ = [
    "COMPRESSION", "COMPRESSION_LEVEL", "COUNT", "DESIGN", "DUPLICATE", "ERROR", "FORMAT_VERSION",
    "GENERATOR", "GENERATOR_VERSION", "GRID_DIGEST", "HASH_MISMATCH", "MALFORMED",
    "MANIFEST_FILE", "MAPS_FILE", "MAPS_SCHEMA", "MISSING_FILE", "MISSIONS_FILE",
    "MISSIONS_SCHEMA", "NOT_FROZEN", "NULLABLE", "POSE_BOUNDS", "POSE_CLOSURE", "POSE_COUNT",
    "POSE_OBSTACLE", "POSE_UNREACHABLE", "REGENERATED", "RUN_FIELDS", "RUN_KEY", "RUNS_FILE",
    "RUNS_SCHEMA", "RUNS_SCHEMA_WITH_PLUGIN", "SCHEMA", "SCHEMAS", "SEEDS", "SELF_HASH_KEY",
    "TABLE_FILES", "UNIT_FIELDS",
    "UNKNOWN_REF", "WARNING", "FrozenMap", "FrozenMission", "Manifest", "Problem", "check_manifest",
    "deep_problems", "export_maps", "freeze", "load_manifest",
]
