"""The manifest's names and shapes: versions, file names, problem kinds and severities, the
Arrow schema of each table, and the public types (FrozenMap, FrozenMission, Manifest, Problem).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa

from mira.campaign.spec import MapSpec, Protocol, RunSpec
from mira.grid.occupancy import OccupancyGrid

GENERATOR_VERSION = "1"
"""Bump when map or mission generation changes (recorded in manifest.yaml)."""
FORMAT_VERSION = 1
"""Layout version of the manifest directory."""

MANIFEST_FILE = "manifest.yaml"
MAPS_FILE = "maps.parquet"
MISSIONS_FILE = "missions.parquet"
RUNS_FILE = "runs.parquet"
TABLE_FILES: tuple[str, ...] = (MAPS_FILE, MISSIONS_FILE, RUNS_FILE)
SELF_HASH_KEY = "manifest_sha256"
COMPRESSION = "zstd"
COMPRESSION_LEVEL = 3

ERROR = "error"
WARNING = "warning"

# Problem kinds reported by check_manifest.
NOT_FROZEN = "not-frozen"
MALFORMED = "malformed"
MISSING_FILE = "missing-file"
HASH_MISMATCH = "hash-mismatch"
SCHEMA = "schema-mismatch"
DUPLICATE = "duplicate-key"
RUN_KEY = "run-key-mismatch"
UNKNOWN_REF = "unknown-reference"
COUNT = "count-mismatch"
DESIGN = "design-mismatch"
GRID_DIGEST = "grid-digest-mismatch"
POSE_COUNT = "pose-count"
POSE_BOUNDS = "pose-out-of-bounds"
POSE_OBSTACLE = "pose-in-obstacle"
POSE_CLOSURE = "pose-on-closure"
POSE_UNREACHABLE = "pose-unreachable"
SEEDS = "seeds-per-unit"
GENERATOR = "generator-version"
REGENERATED = "regenerated-mismatch"
"""`mira validate --deep`: a frozen map or mission differs from the one rebuilt from its spec."""

MAPS_SCHEMA = pa.schema([
    ("map_id", pa.string()), ("family", pa.string()), ("seed", pa.int64()),
    ("height", pa.int32()), ("width", pa.int32()), ("resolution", pa.float64()),
    ("free_bits", pa.binary()), ("digest", pa.string()), ("closures", pa.string()),
    ("spec", pa.string()),
])
MISSIONS_SCHEMA = pa.schema([
    ("mission_id", pa.string()), ("map_id", pa.string()), ("pattern", pa.string()),
    ("n_targets", pa.int32()), ("seed", pa.int64()), ("clearance", pa.float64()),
    ("min_separation", pa.float64()), ("poses", pa.list_(pa.list_(pa.int32()))),
])
RUNS_SCHEMA = pa.schema([
    ("run_key", pa.string()), ("experiment", pa.string()), ("condition", pa.string()),
    ("map_id", pa.string()), ("mission_id", pa.string()), ("algorithm", pa.string()),
    ("profile", pa.string()), ("seed", pa.int64()), ("node_ceiling", pa.int64()),
    ("overrides", pa.string()), ("sequence", pa.string()), ("epochs", pa.int32()),
    ("closure", pa.string()), ("closure_before_leg", pa.int32()),
])
SCHEMAS: dict[str, pa.Schema] = {MAPS_FILE: MAPS_SCHEMA, MISSIONS_FILE: MISSIONS_SCHEMA,
                                 RUNS_FILE: RUNS_SCHEMA}
PLUGIN_FIELD = pa.field("plugin", pa.string())
"""The runs table's optional column: written only when a run names a plug-in planner, so the
manifests of built-in planners keep their bytes (and hashes)."""
RUNS_SCHEMA_WITH_PLUGIN = RUNS_SCHEMA.append(PLUGIN_FIELD)
SCENARIO_FIELDS = (pa.field("bucket", pa.int32()), pa.field("optimum", pa.float64()),
                   pa.field("source", pa.string()))
"""The missions table's optional columns: written only when a mission comes from a scenario
file (bucket, published optimum, `<scen path>:<line>`), so other manifests keep their bytes."""
MISSIONS_SCHEMA_WITH_SCENARIO = pa.schema([*MISSIONS_SCHEMA, *SCENARIO_FIELDS])
NULLABLE = frozenset({"resolution", "node_ceiling", "closure", "closure_before_leg",
                      *(f.name for f in SCENARIO_FIELDS)})
RUN_FIELDS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(RunSpec))
"""Every RunSpec field, in order (the runs table holds them all; `plugin` only if used)."""
UNIT_FIELDS = ("map_id", "mission_id", "algorithm", "profile", "condition")
"""A seed-aggregation unit: the seeds of one configuration on one mission."""


@dataclass(frozen=True, eq=False)
class FrozenMap:
    """A materialised map of a manifest: the grid, its closure events and the spec it came from."""

    map_id: str
    family: str
    grid: OccupancyGrid
    closures: dict[str, np.ndarray]
    spec: MapSpec


@dataclass(frozen=True, eq=False)
class FrozenMission:
    """A materialised mission: its (n, 2) poses (q0 first) on map `map_id`."""

    mission_id: str
    map_id: str
    pattern: str
    n_targets: int
    seed: int
    poses: np.ndarray
    clearance: float = 1.5
    min_separation: float = 6.0
    bucket: int | None = None
    """A scenario mission's bucket (None for a drawn mission)."""
    optimum: float | None = None
    """A scenario mission's published optimal length."""
    source: str | None = None
    """A scenario mission's `<scen path relative to the definition>:<line>`."""


@dataclass(frozen=True, eq=False)
class Manifest:
    """A loaded, hash-verified frozen manifest: what the runner executes."""

    experiment: str
    directory: Path
    protocol: Protocol
    maps: dict[str, FrozenMap]
    missions: dict[str, FrozenMission]
    runs: tuple[RunSpec, ...]
    expected_records: int


@dataclass(frozen=True)
class Problem:
    """One finding of `check_manifest`: kind, a message naming the file, error or warning."""

    kind: str
    message: str
    severity: str = ERROR
