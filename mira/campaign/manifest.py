"""Frozen manifests: a `Design` materialised into hashed Parquet tables plus `manifest.yaml`.

A manifest directory holds (spec DESIGN.md, "Frozen manifest"):

- `maps.parquet`: one row per map: map_id, family, seed, height, width, resolution,
  `free_bits` (`np.packbits` of the row-major free mask), `digest` (`OccupancyGrid.digest`),
  `closures` (JSON `{"event": [[r, c], ...]}`) and `spec` (the MapSpec as canonical JSON).
- `missions.parquet`: one row per mission: mission_id, map_id, pattern, n_targets, seed,
  clearance, min_separation and `poses` (list<list<int32>>, q0 first).
- `runs.parquet`: one row per RunSpec: run_key plus every RunSpec field.
- `manifest.yaml`, written last: experiment, generator and mira versions, protocol, counts, a
  summary of the run table, `files: {name: sha256}` and, on its last line, `manifest_sha256`
  (the SHA-256 of all text above that line), so any edit of any file is detected.

Parquet is written with explicit schemas, zstd, no pandas metadata and no timestamps, so
freezing the same design twice gives byte-identical files. Every file is written atomically,
`manifest.yaml` after the tables: a directory without it is "not frozen".
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib.metadata
import json
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
import yaml

from mira.campaign.spec import Design, MapSpec, MissionSpec, Protocol, RunSpec
from mira.errors import InputError
from mira.grid.families import closure_keep_out, generate_map
from mira.grid.io import closures_path, load_closures, load_grid, save_closures, save_grid
from mira.grid.missions import generate_mission
from mira.grid.occupancy import OccupancyGrid
from mira.util.atomic import write_atomic, write_text_atomic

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
NULLABLE = frozenset({"resolution", "node_ceiling", "closure", "closure_before_leg"})
RUN_FIELDS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(RunSpec))
UNIT_FIELDS = ("map_id", "mission_id", "algorithm", "profile", "condition")
"""A seed-aggregation unit: the seeds of one configuration on one mission."""

_INT_PROTOCOL_FIELDS = frozenset({"seeds_per_unit", "resamples"})
_SHA_RE = re.compile(r"[0-9a-f]{64}")
_SELF_RE = re.compile(rf"{SELF_HASH_KEY}: ([0-9a-f]{{64}})\n?")
_HEADER = ("# MIRA frozen manifest, written by `mira freeze`. Do not edit: `mira validate`\n"
           f"# detects any change ({SELF_HASH_KEY} is the SHA-256 of the text above its line).\n")


# --------------------------------------------------------------------------- public types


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


class _Fatal(InputError):
    """Manifest problems that stop inspection (no manifest.yaml, unusable YAML)."""

    def __init__(self, problems: list[Problem]) -> None:
        super().__init__(_error_message(problems))
        self.problems = problems


def _malformed(message: str) -> _Fatal:
    """A _Fatal holding one 'malformed' problem."""
    return _Fatal([Problem(MALFORMED, message)])


@dataclass
class _Contents:
    """A manifest read into memory (tables plus decoded objects), checked or not."""

    directory: Path
    doc: dict
    tables: dict[str, pa.Table]
    maps: dict[str, FrozenMap]
    missions: dict[str, FrozenMission]
    runs: tuple[RunSpec, ...]

    def path(self, name: str) -> Path:
        """The path of one of the manifest's files (messages name it)."""
        return self.directory / name


# --------------------------------------------------------------------------- freeze


def freeze(design: Design, out_dir: Path, source_dir: Path | None = None) -> Path:
    """Materialise `design` into a hashed manifest directory, so every rerun plans the same runs.

    Maps and missions are built in memory first, then the Parquet tables are written
    atomically and `manifest.yaml` last; a failure leaves no manifest.yaml behind.
    """
    out_dir = Path(out_dir)
    keys = [r.run_key for r in design.runs]
    _check_design(design, keys)
    built = {spec.map_id: _build_map(spec, source_dir) for spec in design.maps}
    maps = {spec.map_id: FrozenMap(spec.map_id, spec.family, built[spec.map_id][0],
                                   built[spec.map_id][1], spec) for spec in design.maps}
    missions = {spec.mission_id: _draw_mission(spec, built[spec.map_id])
                for spec in design.missions}
    tables = {MAPS_FILE: _maps_table(maps.values()),
              MISSIONS_FILE: _missions_table(design.missions, missions),
              RUNS_FILE: _runs_table(design.runs, keys)}
    blobs = {name: _parquet_bytes(table) for name, table in tables.items()}
    doc = _manifest_doc(design, {name: _sha256(blob) for name, blob in blobs.items()})
    contents = _decode(out_dir, doc, tables, [])
    errors = [p for p in _content_problems(contents, None) if p.severity == ERROR]
    if errors:
        raise InputError(f"freezing '{design.experiment}' would give an invalid manifest: "
                         f"{errors[0].message}")
    _write(out_dir, blobs, _manifest_text(doc))
    return out_dir


def _check_design(design: Design, keys: list[str]) -> None:
    """Reject duplicate ids and dangling references before any map is built."""
    where = f"design '{design.experiment}'"
    for what, ids in (("map id", [m.map_id for m in design.maps]),
                      ("mission id", [m.mission_id for m in design.missions]),
                      ("run key", keys)):
        dupes = _repeated(ids)
        if dupes:
            raise InputError(f"{where}: duplicate {what}s: {_few(dupes)}")
    map_ids = {m.map_id for m in design.maps}
    mission_map = {m.mission_id: m.map_id for m in design.missions}
    for m in design.missions:
        if m.map_id not in map_ids:
            raise InputError(f"{where}: mission '{m.mission_id}' names unknown map '{m.map_id}'")
    for r in design.runs:
        if mission_map.get(r.mission_id) != r.map_id:
            raise InputError(f"{where}: run {r.run_key} names mission '{r.mission_id}' on map "
                             f"'{r.map_id}', which the design does not define")


def _repeated(values: Iterable[str]) -> list[str]:
    """Values occurring more than once, in first-occurrence order."""
    seen: set[str] = set()
    out: list[str] = []
    for v in values:
        if v in seen and v not in out:
            out.append(v)
        seen.add(v)
    return out


def _build_map(spec: MapSpec, source_dir: Path | None
               ) -> tuple[OccupancyGrid, dict[str, np.ndarray], np.ndarray]:
    """Build one map (generator or file): grid named by map_id, closures and keep-out mask."""
    try:
        if spec.path is None:
            gen = generate_map(spec.family, spec.seed, spec.height, spec.width, **spec.params)
            grid, closures, keep_out = gen.grid, dict(gen.closures), gen.keep_out
        else:
            if source_dir is None:
                raise InputError(f"map file '{spec.path}' needs a source directory")
            path = Path(source_dir) / spec.path
            grid = load_grid(path)
            closures = load_closures(path, grid.shape)
            keep_out = closure_keep_out(closures, grid.shape)
    except InputError as exc:
        raise type(exc)(f"map '{spec.map_id}': {exc}") from exc
    meta = {"family": spec.family, "seed": spec.seed, "params": dict(spec.params)}
    return OccupancyGrid(grid.free, grid.resolution, spec.map_id, meta), closures, keep_out


def _draw_mission(spec: MissionSpec, built: tuple[OccupancyGrid, dict, np.ndarray]
                  ) -> FrozenMission:
    """Draw one mission on its built map, avoiding the closure keep-out cells."""
    grid, _, keep_out = built
    try:
        mission = generate_mission(grid, spec.pattern, spec.n_targets, spec.seed,
                                   clearance=spec.clearance, min_separation=spec.min_separation,
                                   keep_out=keep_out)
    except InputError as exc:
        raise type(exc)(f"mission '{spec.mission_id}' on map '{spec.map_id}': {exc}") from exc
    return FrozenMission(spec.mission_id, spec.map_id, spec.pattern, int(spec.n_targets),
                         int(spec.seed), mission.poses, float(spec.clearance),
                         float(spec.min_separation))


def _canonical_json(value: Any, what: str) -> str:
    """Canonical JSON (sorted keys, compact); InputError when `value` is not JSON data."""
    try:
        return json.dumps(value, sort_keys=True, separators=(",", ":"), default=_json_scalar)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{what} is not JSON data: {exc}") from exc


def _json_scalar(value: Any) -> Any:
    """JSON fallback for NumPy scalars (YAML loaders and generators may produce them)."""
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"{type(value).__name__} {value!r}")


def _closures_json(closures: Mapping[str, np.ndarray]) -> str:
    """Closure events as compact JSON {"event": [[r, c], ...]} in event order."""
    return json.dumps({k: np.asarray(v, dtype=np.int64).reshape(-1, 2).tolist()
                       for k, v in closures.items()}, separators=(",", ":"))


def _maps_table(maps: Iterable[FrozenMap]) -> pa.Table:
    """The maps table: packed free mask, digest, closures and spec per map."""
    rows = [{"map_id": m.map_id, "family": m.family, "seed": int(m.spec.seed),
             "height": m.grid.height, "width": m.grid.width, "resolution": m.grid.resolution,
             "free_bits": np.packbits(m.grid.free, axis=None).tobytes(),
             "digest": m.grid.digest(), "closures": _closures_json(m.closures),
             "spec": _canonical_json(dataclasses.asdict(m.spec), f"map '{m.map_id}' spec")}
            for m in maps]
    return pa.Table.from_pylist(rows, schema=MAPS_SCHEMA)


def _missions_table(specs: Iterable[MissionSpec], missions: Mapping[str, FrozenMission]
                    ) -> pa.Table:
    """The missions table, in design order."""
    ms = [missions[s.mission_id] for s in specs]
    cols = {"mission_id": [m.mission_id for m in ms], "map_id": [m.map_id for m in ms],
            "pattern": [m.pattern for m in ms], "n_targets": [m.n_targets for m in ms],
            "seed": [m.seed for m in ms], "clearance": [m.clearance for m in ms],
            "min_separation": [m.min_separation for m in ms],
            "poses": [m.poses.tolist() for m in ms]}
    return pa.Table.from_pydict(cols, schema=MISSIONS_SCHEMA)


def _runs_table(runs: tuple[RunSpec, ...], keys: list[str]) -> pa.Table:
    """The runs table, built column by column (Exp.1 has 50,400 rows)."""
    cols: dict[str, list] = {"run_key": keys}
    for name in RUN_FIELDS:
        cols[name] = [getattr(r, name) for r in runs]
    return pa.Table.from_pydict(cols, schema=RUNS_SCHEMA)


def _parquet_bytes(table: pa.Table) -> bytes:
    """Serialise a table to Parquet with fixed settings, so equal tables give equal bytes."""
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, compression=COMPRESSION, compression_level=COMPRESSION_LEVEL,
                   write_statistics=False)
    return sink.getvalue().to_pybytes()


def _sha256(data: bytes) -> str:
    """Hex SHA-256 of bytes."""
    return hashlib.sha256(data).hexdigest()


def _mira_version() -> str:
    """The installed mira version ('unknown' when not installed)."""
    try:
        return importlib.metadata.version("mira")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def _summary(runs: Iterable[RunSpec]) -> dict[str, list]:
    """Distinct conditions, algorithms, profiles, node ceilings and seeds of the run table."""
    runs = list(runs)

    def distinct(name: str) -> list:
        """Sorted distinct values of one field, None last."""
        values = {getattr(r, name) for r in runs}
        return sorted(v for v in values if v is not None) + ([None] if None in values else [])

    return {name + "s": distinct(name)
            for name in ("condition", "algorithm", "profile", "node_ceiling", "seed")}


def _manifest_doc(design: Design, hashes: dict[str, str]) -> dict:
    """The manifest.yaml content (without the self hash)."""
    return {
        "format": FORMAT_VERSION,
        "experiment": design.experiment,
        "generator_version": GENERATOR_VERSION,
        "mira_version": _mira_version(),
        "protocol": dataclasses.asdict(design.protocol),
        "counts": {"maps": len(design.maps), "missions": len(design.missions),
                   "run_keys": len(design.runs), "expected_records": design.expected_records},
        "summary": _summary(design.runs),
        "files": dict(hashes),
    }


class _Dumper(yaml.SafeDumper):
    """YAML dumper writing lists inline (mappings stay in block style)."""


_Dumper.add_representer(
    list, lambda d, v: d.represent_sequence("tag:yaml.org,2002:seq", v, flow_style=True))


def _manifest_text(doc: dict) -> str:
    """manifest.yaml text: header, YAML body, then the self hash of everything above it."""
    body = _HEADER + yaml.dump(doc, Dumper=_Dumper, sort_keys=False, allow_unicode=True,
                               default_flow_style=False, width=100)
    return body + f"{SELF_HASH_KEY}: {_sha256(body.encode('utf-8'))}\n"


def _write(out_dir: Path, blobs: dict[str, bytes], text: str) -> None:
    """Write the tables atomically, then manifest.yaml; drop an old manifest.yaml first."""
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / MANIFEST_FILE).unlink(missing_ok=True)
    for name, blob in blobs.items():
        write_atomic(out_dir / name, lambda tmp, b=blob: tmp.write_bytes(b))
    write_text_atomic(out_dir / MANIFEST_FILE, text)


# --------------------------------------------------------------------------- load and check


def load_manifest(directory: Path) -> Manifest:
    """Load a frozen manifest after verifying every hash; InputError naming the file if bad."""
    directory = Path(directory)
    doc, problems = _read_doc(directory)
    problems += _file_problems(directory, doc)
    _raise_errors(problems)
    tables = _read_tables(directory, problems)
    _raise_errors(problems)
    contents = _decode(directory, doc, tables, problems)
    _raise_errors(problems)
    _raise_errors(_content_problems(contents, None))
    return Manifest(doc["experiment"], directory, _protocol(doc, directory), contents.maps,
                    contents.missions, contents.runs, doc["counts"]["expected_records"])


def check_manifest(directory: Path, design: Design | None = None) -> list[Problem]:
    """Every problem of a manifest directory (for `mira validate`); never raises for bad input."""
    directory = Path(directory)
    try:
        doc, problems = _read_doc(directory)
    except _Fatal as exc:
        return exc.problems
    problems += _file_problems(directory, doc)
    tables = _read_tables(directory, problems)
    if len(tables) < len(SCHEMAS):
        return problems
    contents = _decode(directory, doc, tables, problems)
    return problems + _content_problems(contents, design)


def _error_message(problems: list[Problem]) -> str:
    """The first error-level problem's message, with how many more there are."""
    errors = [p for p in problems if p.severity == ERROR]
    if not errors:
        return ""
    n = len(errors) - 1
    more = f" (and {n} more problem{'s' if n > 1 else ''}; run `mira validate`)" if n else ""
    return errors[0].message + more


def _raise_errors(problems: list[Problem]) -> None:
    """Raise InputError when any problem is an error (warnings pass)."""
    message = _error_message(problems)
    if message:
        raise InputError(message)


def _read_doc(directory: Path) -> tuple[dict, list[Problem]]:
    """Verify manifest.yaml's self hash, then parse it; _Fatal when absent or unusable."""
    path = directory / MANIFEST_FILE
    if not path.is_file():
        raise _Fatal([Problem(NOT_FROZEN, f"'{directory}' is not frozen: {MANIFEST_FILE} is "
                                          "missing (run `mira freeze`)")])
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise _malformed(f"{path}: cannot read the manifest: {exc}") from exc
    hash_problems = _self_hash_problems(text, path)
    try:
        doc = yaml.safe_load(text)
        _check_doc(doc, path)
    except yaml.YAMLError as exc:
        raise _Fatal([*hash_problems, Problem(MALFORMED, f"{path}: not valid YAML: {exc}")]
                     ) from exc
    except _Fatal as exc:
        raise _Fatal(hash_problems + exc.problems) from exc
    return doc, hash_problems


def _self_hash_problems(text: str, path: Path) -> list[Problem]:
    """A hash-mismatch problem when manifest.yaml's text differs from its manifest_sha256."""
    lines = text.splitlines(keepends=True)
    match = _SELF_RE.fullmatch(lines[-1]) if lines else None
    if match is None:
        return [Problem(HASH_MISMATCH, f"{path}: the last line must be '{SELF_HASH_KEY}: "
                                       "<sha256>' (the manifest was edited after freezing)")]
    actual = _sha256("".join(lines[:-1]).encode("utf-8"))
    if actual != match.group(1):
        return [Problem(HASH_MISMATCH, f"{path}: content SHA-256 {actual[:12]}... does not match "
                                       f"{SELF_HASH_KEY} {match.group(1)[:12]}... (the manifest "
                                       "was edited after freezing)")]
    return []


def _check_doc(doc: Any, path: Path) -> None:
    """_Fatal (malformed) unless manifest.yaml has every field the loader needs."""
    def need(cond: bool, what: str) -> None:
        """Raise the malformed problem `what` unless `cond`."""
        if not cond:
            raise _malformed(f"{path}: {what}")

    need(isinstance(doc, dict), "expected a YAML mapping")
    need(isinstance(doc.get("experiment"), str), "field 'experiment' must be a string")
    need(isinstance(doc.get("generator_version"), str),
         "field 'generator_version' must be a string")
    need(isinstance(doc.get("protocol"), dict), "field 'protocol' must be a mapping")
    counts = doc.get("counts")
    need(isinstance(counts, dict), "field 'counts' must be a mapping")
    for key in ("maps", "missions", "run_keys", "expected_records"):
        need(_is_int(counts.get(key)), f"field 'counts.{key}' must be an integer")
    need(isinstance(doc.get("summary", {}), dict), "field 'summary' must be a mapping")
    files = doc.get("files")
    need(isinstance(files, dict), "field 'files' must be a mapping")
    for name in TABLE_FILES:
        need(isinstance(files.get(name), str) and bool(_SHA_RE.fullmatch(files[name])),
             f"field 'files' must give the SHA-256 of {name}")
    _protocol(doc, path.parent)


def _is_int(value: Any) -> bool:
    """True for an int that is not a bool."""
    return isinstance(value, int) and not isinstance(value, bool)


def _protocol(doc: dict, directory: Path) -> Protocol:
    """The manifest's Protocol; _Fatal (malformed) for unknown fields or non-numeric values."""
    where = f"{directory / MANIFEST_FILE}: field 'protocol'"
    fields = doc["protocol"]
    try:
        protocol = Protocol(**fields)
    except TypeError as exc:
        raise _malformed(f"{where}: {exc}") from exc
    for name, value in dataclasses.asdict(protocol).items():
        integral = name in _INT_PROTOCOL_FIELDS
        ok = (value is None and name == "seeds_per_unit") or (
            _is_int(value) if integral else isinstance(value, int | float)
            and not isinstance(value, bool))
        if not ok:
            kind = "an integer" if integral else "a number"
            raise _malformed(f"{where}.{name} must be {kind}, got {value!r}")
    return protocol


def _file_problems(directory: Path, doc: dict) -> list[Problem]:
    """Missing tables and tables whose SHA-256 differs from manifest.yaml."""
    problems = []
    for name in TABLE_FILES:
        path = directory / name
        if not path.is_file():
            problems.append(Problem(MISSING_FILE, f"{path}: missing (listed in {MANIFEST_FILE})"))
            continue
        try:
            actual, expected = _sha256(path.read_bytes()), doc["files"][name]
        except OSError as exc:
            problems.append(Problem(MALFORMED, f"{path}: cannot read: {exc.strerror or exc}"))
            continue
        if actual != expected:
            problems.append(Problem(HASH_MISMATCH, f"{path}: SHA-256 {actual[:12]}... does not "
                                    f"match {MANIFEST_FILE} ({expected[:12]}...): the file "
                                    "changed after freezing"))
    return problems


def _read_tables(directory: Path, problems: list[Problem]) -> dict[str, pa.Table]:
    """Read every present table whose schema is right; problems for unreadable or wrong ones."""
    tables = {}
    for name, schema in SCHEMAS.items():
        path = directory / name
        if not path.is_file():
            continue
        try:
            table = pq.read_table(path)
            table.validate(full=True)   # e.g. invalid UTF-8 in a string column
            found = _schema_problems(path, table, schema)
        except (pa.ArrowException, OSError, ValueError) as exc:
            problems.append(Problem(MALFORMED, f"{path}: not a readable Parquet file ({exc})"))
            continue
        if found:
            problems.extend(found)
        else:
            tables[name] = table.select(schema.names)
    return tables


def _schema_problems(path: Path, table: pa.Table, schema: pa.Schema) -> list[Problem]:
    """Missing, extra, mistyped or null-holding columns of one table."""
    names = set(table.schema.names)
    missing = [n for n in schema.names if n not in names]
    extra = [n for n in table.schema.names if n not in set(schema.names)]
    problems = []
    if missing:
        problems.append(Problem(SCHEMA, f"{path}: missing columns: {', '.join(missing)}"))
    if extra:
        problems.append(Problem(SCHEMA, f"{path}: unexpected columns: {', '.join(extra)}"))
    for f in schema:
        if f.name not in names:
            continue
        col = table.column(f.name)
        if not col.type.equals(f.type):
            problems.append(Problem(SCHEMA, f"{path}: column '{f.name}' has type {col.type}, "
                                            f"expected {f.type}"))
        elif col.null_count and f.name not in NULLABLE:
            problems.append(Problem(SCHEMA, f"{path}: column '{f.name}' has {col.null_count} "
                                            "null values"))
    return problems


# --------------------------------------------------------------------------- decoding


def _decode(directory: Path, doc: dict, tables: dict[str, pa.Table],
            problems: list[Problem]) -> _Contents:
    """Decode the tables into FrozenMap / FrozenMission / RunSpec objects (problems if bad)."""
    maps = _decode_maps(directory / MAPS_FILE, tables[MAPS_FILE], problems)
    missions = _decode_missions(directory / MISSIONS_FILE, tables[MISSIONS_FILE], problems)
    runs = _decode_runs(tables[RUNS_FILE])
    return _Contents(directory, doc, tables, maps, missions, runs)


def _decode_maps(path: Path, table: pa.Table, problems: list[Problem]) -> dict[str, FrozenMap]:
    """FrozenMaps by id (first of duplicates); malformed rows and digest mismatches reported."""
    out: dict[str, FrozenMap] = {}
    for row in table.to_pylist():
        try:
            fmap = _decode_map(row)
        except (ValueError, TypeError, KeyError) as exc:
            problems.append(Problem(MALFORMED, f"{path}: map '{row['map_id']}': {exc}"))
            continue
        if fmap.grid.digest() != row["digest"]:
            problems.append(Problem(GRID_DIGEST, f"{path}: map '{row['map_id']}': the grid's "
                                                 "digest does not match its 'digest' column"))
        out.setdefault(fmap.map_id, fmap)
    return out


def _decode_map(row: dict) -> FrozenMap:
    """One maps-table row as a FrozenMap; ValueError/TypeError when a field is malformed."""
    h, w = row["height"], row["width"]
    if h < 1 or w < 1:
        raise ValueError(f"size {h}x{w} is not positive")
    bits = np.frombuffer(row["free_bits"], dtype=np.uint8)
    if bits.size != (h * w + 7) // 8:
        raise ValueError(f"free_bits has {bits.size} bytes, a {h}x{w} grid needs "
                         f"{(h * w + 7) // 8}")
    free = np.unpackbits(bits, count=h * w).reshape(h, w).astype(bool)
    spec = MapSpec(**json.loads(row["spec"]))
    meta = {"family": row["family"], "seed": row["seed"], "digest": row["digest"]}
    grid = OccupancyGrid(free, row["resolution"], row["map_id"], meta)
    return FrozenMap(row["map_id"], row["family"], grid, _decode_closures(row["closures"], h, w),
                     spec)


def _decode_closures(text: str, h: int, w: int) -> dict[str, np.ndarray]:
    """Closure JSON as read-only (k, 2) int64 arrays, checked against the grid size."""
    doc = json.loads(text)
    if not isinstance(doc, dict):
        raise ValueError("closures must be a JSON object")
    out = {}
    for event, cells in doc.items():
        arr = np.array(cells, dtype=np.int64).reshape(-1, 2)
        if len(arr) and ((arr < 0).any() or (arr[:, 0] >= h).any() or (arr[:, 1] >= w).any()):
            raise ValueError(f"closure event '{event}' has cells outside the {h}x{w} grid")
        arr.setflags(write=False)
        out[event] = arr
    return out


def _decode_missions(path: Path, table: pa.Table,
                     problems: list[Problem]) -> dict[str, FrozenMission]:
    """FrozenMissions by id (first of duplicates); malformed pose lists reported."""
    out: dict[str, FrozenMission] = {}
    for row in table.to_pylist():
        poses = row["poses"]
        if not all(p is not None and len(p) == 2 and None not in p for p in poses):
            problems.append(Problem(MALFORMED, f"{path}: mission '{row['mission_id']}': every "
                                               "pose must be a [row, col] pair"))
            continue
        arr = np.array(poses, dtype=np.int64).reshape(-1, 2)
        arr.setflags(write=False)
        mission = FrozenMission(row["mission_id"], row["map_id"], row["pattern"],
                                row["n_targets"], row["seed"], arr, row["clearance"],
                                row["min_separation"])
        out.setdefault(mission.mission_id, mission)
    return out


def _decode_runs(table: pa.Table) -> tuple[RunSpec, ...]:
    """RunSpecs from the runs table, column by column."""
    cols = [table.column(name).to_pylist() for name in RUN_FIELDS]
    return tuple(RunSpec(*values) for values in zip(*cols, strict=True))


# --------------------------------------------------------------------------- content checks


def _content_problems(c: _Contents, design: Design | None) -> list[Problem]:
    """Every check that needs the decoded tables (and the design when given)."""
    problems = (_duplicate_problems(c) + _run_key_problems(c) + _reference_problems(c)
                + _count_problems(c) + _pose_problems(c) + _seed_problems(c)
                + _generator_problems(c))
    if design is not None:
        problems += _design_problems(c, design)
    return problems


def _few(items: Iterable[object], limit: int = 3) -> str:
    """At most `limit` items, comma-separated, with '(+N more)'."""
    items = [str(i) for i in items]
    head = ", ".join(items[:limit])
    return head + (f" (+{len(items) - limit} more)" if len(items) > limit else "")


def _repeats(column: pa.ChunkedArray) -> list[tuple[str, int]]:
    """(value, count) for every value appearing more than once in a column."""
    counts = pc.value_counts(column)
    mask = pc.greater(counts.field("counts"), 1)
    return list(zip(pc.filter(counts.field("values"), mask).to_pylist(),
                    pc.filter(counts.field("counts"), mask).to_pylist(), strict=True))


def _duplicate_problems(c: _Contents) -> list[Problem]:
    """Duplicate map ids, mission ids and run keys."""
    problems = []
    for name, column, what in ((MAPS_FILE, "map_id", "map ids"),
                               (MISSIONS_FILE, "mission_id", "mission ids"),
                               (RUNS_FILE, "run_key", "run keys")):
        reps = _repeats(c.tables[name].column(column))
        if reps:
            problems.append(Problem(DUPLICATE, f"{c.path(name)}: {len(reps)} duplicate {what}: "
                                               f"{_few(f'{v} ({n}x)' for v, n in reps)}"))
    return problems


def _run_key_problems(c: _Contents) -> list[Problem]:
    """Rows whose run_key is not the hash of their fields (a field edited after freezing)."""
    stored = c.tables[RUNS_FILE].column("run_key").to_pylist()
    bad = [k for k, r in zip(stored, c.runs, strict=True) if r.run_key != k]
    problems = [Problem(RUN_KEY, f"{c.path(RUNS_FILE)}: {len(bad)} rows whose run_key does "
                                 f"not match their fields: {_few(bad)}")] if bad else []
    overrides = pc.unique(c.tables[RUNS_FILE].column("overrides")).to_pylist()
    bad_json = [o for o in overrides if not _is_json_object(o)]
    if bad_json:
        problems.append(Problem(MALFORMED, f"{c.path(RUNS_FILE)}: overrides that are not a "
                                           f"JSON object: {_few(map(repr, bad_json))}"))
    return problems


def _is_json_object(text: str) -> bool:
    """True when `text` parses as a JSON object."""
    try:
        return isinstance(json.loads(text), dict)
    except ValueError:
        return False


def _distinct_rows(table: pa.Table, columns: list[str]) -> list[dict]:
    """Distinct combinations of some columns (group_by without aggregates)."""
    return table.group_by(columns).aggregate([]).to_pylist()


def _reference_problems(c: _Contents) -> list[Problem]:
    """Missions and runs naming unknown maps, missions or closure events."""
    problems = []
    missions = c.tables[MISSIONS_FILE]
    unknown = sorted(set(missions.column("map_id").to_pylist()) - set(c.maps))
    if unknown:
        problems.append(Problem(UNKNOWN_REF, f"{c.path(MISSIONS_FILE)}: missions name unknown "
                                             f"maps: {_few(unknown)}"))
    runs, runs_path = c.tables[RUNS_FILE], c.path(RUNS_FILE)
    bad_maps, bad_missions, bad_pairs = set(), set(), []
    for row in _distinct_rows(runs, ["map_id", "mission_id"]):
        mission = c.missions.get(row["mission_id"])
        if row["map_id"] not in c.maps:
            bad_maps.add(row["map_id"])
        if mission is None:
            bad_missions.add(row["mission_id"])
        elif mission.map_id != row["map_id"]:
            bad_pairs.append(f"{row['mission_id']} (on map {mission.map_id}, runs say "
                             f"{row['map_id']})")
    for what, items in (("maps", sorted(bad_maps)), ("missions", sorted(bad_missions)),
                        ("missions on another map", bad_pairs)):
        if items:
            problems.append(Problem(UNKNOWN_REF, f"{runs_path}: run keys reference unknown "
                                                 f"{what}: {_few(items)}"))
    return problems + _closure_ref_problems(c)


def _closure_ref_problems(c: _Contents) -> list[Problem]:
    """Runs naming a closure event their map does not have."""
    runs = c.tables[RUNS_FILE]
    with_closure = runs.filter(pc.is_valid(runs.column("closure")))
    bad = [f"{r['closure']} on {r['map_id']}"
           for r in _distinct_rows(with_closure, ["map_id", "closure"])
           if r["map_id"] in c.maps and r["closure"] not in c.maps[r["map_id"]].closures]
    if not bad:
        return []
    return [Problem(UNKNOWN_REF, f"{c.path(RUNS_FILE)}: run keys reference unknown closure "
                                 f"events: {_few(bad)}")]


def _count_problems(c: _Contents) -> list[Problem]:
    """Table sizes and the run-table summary differing from manifest.yaml."""
    counts, problems = c.doc["counts"], []
    manifest = c.path(MANIFEST_FILE)
    for key, name in (("maps", MAPS_FILE), ("missions", MISSIONS_FILE), ("run_keys", RUNS_FILE)):
        rows = c.tables[name].num_rows
        if counts[key] != rows:
            problems.append(Problem(COUNT, f"{manifest}: counts.{key} is {counts[key]} but "
                                           f"{c.path(name)} has {rows} rows"))
    summary = c.doc.get("summary")
    if summary is not None and summary != _summary(c.runs):
        keys = [k for k, v in _summary(c.runs).items() if summary.get(k) != v]
        problems.append(Problem(COUNT, f"{manifest}: summary ({_few(keys)}) does not match "
                                       f"{c.path(RUNS_FILE)}"))
    return problems


def _pose_problems(c: _Contents) -> list[Problem]:
    """Per mission: pose count, and every pose in bounds, free, off closures and reachable."""
    problems = []
    path = c.path(MISSIONS_FILE)
    for m in c.missions.values():
        where = f"{path}: mission '{m.mission_id}' on map '{m.map_id}'"
        if len(m.poses) != m.n_targets + 1:
            problems.append(Problem(POSE_COUNT, f"{where}: {len(m.poses)} poses, n_targets "
                                                f"{m.n_targets} needs {m.n_targets + 1}"))
        fmap = c.maps.get(m.map_id)
        if fmap is not None:
            problems += _mission_pose_problems(where, m.poses, fmap)
    return problems


def _closed_mask(fmap: FrozenMap) -> np.ndarray:
    """Cells any closure event of the map blocks."""
    mask = np.zeros(fmap.grid.shape, dtype=bool)
    for cells in fmap.closures.values():
        mask[cells[:, 0], cells[:, 1]] = True
    return mask


def _mission_pose_problems(where: str, poses: np.ndarray, fmap: FrozenMap) -> list[Problem]:
    """Problems of one mission's poses on its map (each leg 4-connected)."""
    grid, problems = fmap.grid, []
    labels = grid.components[0]
    closed = _closed_mask(fmap)
    prev: tuple[int, int, int] | None = None
    for i, (r, col) in enumerate(poses.tolist()):
        label = f"{'pose 0 (q0)' if i == 0 else f'pose {i}'} at ({r},{col})"
        if not grid.in_bounds(r, col):
            problems.append(Problem(POSE_BOUNDS, f"{where}: {label} is outside the "
                                                 f"{grid.height}x{grid.width} grid"))
            prev = None
            continue
        if not grid.free[r, col]:
            problems.append(Problem(POSE_OBSTACLE, f"{where}: {label} is in an obstacle"))
            prev = None
            continue
        if closed[r, col]:
            problems.append(Problem(POSE_CLOSURE, f"{where}: {label} is on a closure cell"))
        if prev is not None and labels[r, col] != prev[2]:
            problems.append(Problem(POSE_UNREACHABLE, f"{where}: {label} is not reachable from "
                                                      f"pose {i - 1} at ({prev[0]},{prev[1]}) "
                                                      "(different 4-connected components)"))
        prev = (r, col, int(labels[r, col]))
    return problems


def _seed_problems(c: _Contents) -> list[Problem]:
    """A warning when the seeds per unit differ from the protocol's prescribed count."""
    prescribed = _protocol(c.doc, c.directory).seeds_per_unit
    runs = c.tables[RUNS_FILE]
    if prescribed is None or runs.num_rows == 0:
        return []
    units = runs.group_by(list(UNIT_FIELDS)).aggregate([("seed", "count_distinct")])
    extremes = pc.min_max(units.column("seed_count_distinct"))
    lo, hi = extremes["min"].as_py(), extremes["max"].as_py()
    if lo == hi == prescribed:
        return []
    have = str(lo) if lo == hi else f"{lo}-{hi}"
    tail = (f"the {prescribed}/{prescribed} robust-success endpoint is not testable"
            if lo < prescribed else "more seeds than prescribed")
    return [Problem(SEEDS, f"{c.path(RUNS_FILE)}: {have} seeds per unit, the protocol "
                           f"prescribed {prescribed}: {tail}", WARNING)]


def _generator_problems(c: _Contents) -> list[Problem]:
    """A warning when the manifest was frozen by another map/mission generator version."""
    version = c.doc["generator_version"]
    if version == GENERATOR_VERSION:
        return []
    return [Problem(GENERATOR, f"{c.path(MANIFEST_FILE)}: frozen with generator version "
                               f"{version}, this mira has {GENERATOR_VERSION}: re-freezing would "
                               "give different maps or missions", WARNING)]


def _design_problems(c: _Contents, design: Design) -> list[Problem]:
    """Differences between the manifest and the experiment's current design."""
    counts, where = c.doc["counts"], f"{c.directory}"
    found = {"maps": len(design.maps), "missions": len(design.missions),
             "run_keys": len(design.runs), "expected_records": design.expected_records}
    problems = [Problem(DESIGN, f"{where}: the design has {n} {key.replace('_', ' ')}, "
                                f"{MANIFEST_FILE} says {counts[key]}")
                for key, n in found.items() if counts[key] != n]
    if c.doc["experiment"] != design.experiment:
        problems.append(Problem(DESIGN, f"{where}: manifest of experiment "
                                        f"'{c.doc['experiment']}', design '{design.experiment}'"))
    if _protocol(c.doc, c.directory) != design.protocol:
        problems.append(Problem(DESIGN, f"{where}: the protocol differs from the design's"))
    return problems + _design_key_problems(c, design)


def _design_key_problems(c: _Contents, design: Design) -> list[Problem]:
    """Run keys, map specs and mission specs present on one side only or changed."""
    problems = []
    ours = set(c.tables[RUNS_FILE].column("run_key").to_pylist())
    theirs = {r.run_key for r in design.runs}
    for what, keys in (("not in the manifest", theirs - ours),
                       ("not in the design", ours - theirs)):
        if keys:
            problems.append(Problem(DESIGN, f"{c.path(RUNS_FILE)}: {len(keys)} run keys {what}: "
                                            f"{_few(sorted(keys))}"))
    changed = [s.map_id for s in design.maps
               if s.map_id in c.maps and c.maps[s.map_id].spec != _json_roundtrip(s)]
    changed += [s.mission_id for s in design.missions if _mission_changed(c, s)]
    if changed:
        problems.append(Problem(DESIGN, f"{c.directory}: maps or missions changed since "
                                        f"freezing: {_few(changed)}"))
    return problems


def _json_roundtrip(spec: MapSpec) -> MapSpec:
    """The spec as the manifest stores it (params through canonical JSON)."""
    return MapSpec(**json.loads(_canonical_json(dataclasses.asdict(spec), spec.map_id)))


def _mission_changed(c: _Contents, spec: MissionSpec) -> bool:
    """True when a frozen mission was drawn from different settings than `spec`."""
    m = c.missions.get(spec.mission_id)
    return m is not None and (m.map_id, m.pattern, m.n_targets, m.seed, m.clearance,
                              m.min_separation) != (spec.map_id, spec.pattern, spec.n_targets,
                                                    spec.seed, spec.clearance,
                                                    spec.min_separation)


# --------------------------------------------------------------------------- export


def export_maps(manifest: Manifest, out_dir: Path) -> list[Path]:
    """Write every map as Moving AI `<map_id>.map` plus closures sidecars, for other tools."""
    out_dir = Path(out_dir)
    written = []
    for fmap in manifest.maps.values():
        if not fmap.map_id or "/" in fmap.map_id or "\\" in fmap.map_id \
                or fmap.map_id.startswith("."):
            raise InputError(f"map id {fmap.map_id!r} cannot be used as a file name")
        path = out_dir / f"{fmap.map_id}.map"
        save_grid(fmap.grid, path)
        written.append(path)
        if fmap.closures:
            save_closures(fmap.closures, path)
            written.append(closures_path(path))
    return written
