"""Byte-exact encoding of a manifest: the three Arrow tables and their Parquet bytes,
manifest.yaml's text with its self hash, SHA-256, canonical JSON and the run-table summary.

Fixed settings throughout, so freezing the same design twice gives identical bytes.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib.metadata
import json
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import yaml

from mira.campaign.manifest.layout import (
    COMPRESSION,
    COMPRESSION_LEVEL,
    FORMAT_VERSION,
    GENERATOR_VERSION,
    MAPS_SCHEMA,
    MISSIONS_SCHEMA,
    MISSIONS_SCHEMA_WITH_SCENARIO,
    RUNS_SCHEMA,
    RUNS_SCHEMA_WITH_PLUGIN,
    SELF_HASH_KEY,
    FrozenMap,
    FrozenMission,
)
from mira.campaign.spec import Design, MissionSpec, RunSpec
from mira.errors import InputError

_HEADER = ("# MIRA frozen manifest, written by `mira freeze`. Do not edit: `mira validate`\n"
           f"# detects any change ({SELF_HASH_KEY} is the SHA-256 of the text above its line).\n")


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
    if not any(m.source is not None for m in ms):
        return pa.Table.from_pydict(cols, schema=MISSIONS_SCHEMA)
    cols.update(bucket=[m.bucket for m in ms], optimum=[m.optimum for m in ms],
                source=[m.source for m in ms])
    return pa.Table.from_pydict(cols, schema=MISSIONS_SCHEMA_WITH_SCENARIO)


def _runs_table(runs: tuple[RunSpec, ...], keys: list[str]) -> pa.Table:
    """The runs table, built column by column (Exp.1 has 50,400 rows)."""
    cols: dict[str, list] = {"run_key": keys}
    with_plugin = any(r.plugin for r in runs)
    schema = RUNS_SCHEMA_WITH_PLUGIN if with_plugin else RUNS_SCHEMA
    for name in schema.names[1:]:
        cols[name] = [getattr(r, name) for r in runs]
    return pa.Table.from_pydict(cols, schema=schema)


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
