"""Reading a manifest directory: manifest.yaml (self hash, required fields, protocol), each
table's SHA-256 and schema, and decoding the rows into FrozenMap / FrozenMission / RunSpec.

Problems found on the way are collected as `Problem`s; `_Fatal` stops inspection.
"""

from __future__ import annotations

import dataclasses
import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import yaml

from mira.campaign.manifest.encode import _sha256
from mira.campaign.manifest.layout import (
    ERROR,
    GRID_DIGEST,
    HASH_MISMATCH,
    MALFORMED,
    MANIFEST_FILE,
    MAPS_FILE,
    MISSING_FILE,
    MISSIONS_FILE,
    MISSIONS_SCHEMA_WITH_SCENARIO,
    NOT_FROZEN,
    NULLABLE,
    PLUGIN_FIELD,
    RUN_FIELDS,
    RUNS_FILE,
    RUNS_SCHEMA_WITH_PLUGIN,
    SCENARIO_FIELDS,
    SCHEMA,
    SCHEMAS,
    SELF_HASH_KEY,
    TABLE_FILES,
    FrozenMap,
    FrozenMission,
    Problem,
)
from mira.campaign.spec import MapSpec, Protocol, RunSpec
from mira.errors import InputError
from mira.grid.occupancy import OccupancyGrid
from mira.util.numbers import is_int

_INT_PROTOCOL_FIELDS = frozenset({"seeds_per_unit", "resamples"})
_SHA_RE = re.compile(r"[0-9a-f]{64}")
_SELF_RE = re.compile(rf"{SELF_HASH_KEY}: ([0-9a-f]{{64}})\n?")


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
        need(is_int(counts.get(key)), f"field 'counts.{key}' must be an integer")
    need(isinstance(doc.get("summary", {}), dict), "field 'summary' must be a mapping")
    files = doc.get("files")
    need(isinstance(files, dict), "field 'files' must be a mapping")
    for name in TABLE_FILES:
        need(isinstance(files.get(name), str) and bool(_SHA_RE.fullmatch(files[name])),
             f"field 'files' must give the SHA-256 of {name}")
    _protocol(doc, path.parent)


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
            is_int(value) if integral else isinstance(value, int | float)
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
            if name == RUNS_FILE and PLUGIN_FIELD.name in table.schema.names:
                schema = RUNS_SCHEMA_WITH_PLUGIN
            if name == MISSIONS_FILE and SCENARIO_FIELDS[0].name in table.schema.names:
                schema = MISSIONS_SCHEMA_WITH_SCENARIO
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
                                row["min_separation"], row.get("bucket"), row.get("optimum"),
                                row.get("source"))
        out.setdefault(mission.mission_id, mission)
    return out


def _decode_runs(table: pa.Table) -> tuple[RunSpec, ...]:
    """RunSpecs from the runs table, column by column."""
    names = [n for n in RUN_FIELDS if n in table.schema.names]  # `plugin` (last) is optional
    cols = [table.column(name).to_pylist() for name in names]
    return tuple(RunSpec(*values) for values in zip(*cols, strict=True))
