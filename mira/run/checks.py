"""The results check: an experiment's records against its manifest (`mira validate`).

Missing, duplicated or unknown keys, identities that differ from the manifest's run, bad
statuses, times and ceilings, and every `validated` record's stored waypoints validated again
on the manifest's map (the same per-map-version validation `evaluate_mission` ran).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from mira.campaign.spec import RunSpec
from mira.errors import InputError
from mira.evaluate.mission import validate_by_map_version
from mira.planners.base import STATUS_OK, STATUSES
from mira.records.io import part_files, read_part
from mira.records.schema import records_dir
from mira.run.one import run_inputs
from mira.validate.validator import ValidationReport

if TYPE_CHECKING:
    from mira.campaign.manifest import Manifest

_CHECK_COLUMNS = ["run_key", "experiment", "condition", "map_id", "mission_id", "algorithm",
                  "profile", "seed", "status", "validated", "wall_time_s", "node_ceiling",
                  "nodes_resident_max", "path_length", "waypoints"]
_IDENTITY_CHECK = ("experiment", "condition", "map_id", "mission_id", "algorithm", "profile",
                   "seed")
MAX_LISTED = 10


def revalidate(manifest: Manifest, run: RunSpec, waypoints: Sequence[object]
               ) -> ValidationReport:
    """Validate stored waypoints again on the manifest's map (closed map from the closure on)."""
    fmap, poses, updates = run_inputs(manifest, run)
    legs = [np.asarray(leg, dtype=np.int64).reshape(-1, 2) for leg in waypoints]
    return validate_by_map_version(fmap.grid, poses, legs, updates)


def _listed(keys: Sequence[str]) -> str:
    shown = ", ".join(keys[:MAX_LISTED])
    return shown + (f" (+{len(keys) - MAX_LISTED} more)" if len(keys) > MAX_LISTED else "")


def _key_problems(expected: dict[str, RunSpec], rows: list[dict]) -> list[str]:
    counts: dict[str, list[str]] = {}
    for row in rows:
        counts.setdefault(row["run_key"], []).append(row["_part"])
    missing = [k for k in expected if k not in counts]
    dup = [f"{k} x{len(v)} ({', '.join(sorted(set(v)))})" for k, v in counts.items()
           if len(v) > 1]
    unknown = [k for k in counts if k not in expected]
    problems = []
    if missing:
        problems.append(f"missing: {len(missing)} expected run key(s) have no record: "
                        f"{_listed(missing)}")
    if dup:
        problems.append(f"duplicated: {len(dup)} run key(s) recorded more than once: "
                        f"{_listed(dup)}")
    if unknown:
        problems.append(f"unknown: {len(unknown)} recorded run key(s) are not in the manifest: "
                        f"{_listed(unknown)}")
    return problems


def _bad_time(x: float | None) -> bool:
    return x is None or not math.isfinite(x) or x < 0


def _validated_problems(manifest: Manifest, run: RunSpec, row: dict) -> list[str]:
    key, out = row["run_key"], []
    if row["status"] != STATUS_OK:
        out.append(f"record {key}: validated but status is '{row['status']}'")
    wall = row["wall_time_s"]
    if not _bad_time(wall) and wall > manifest.protocol.deadline_s:
        out.append(f"record {key}: validated but wall_time_s {wall:.3f} exceeds the deadline "
                   f"{manifest.protocol.deadline_s:g} s")
    try:
        rep = revalidate(manifest, run, row["waypoints"] or [])
    except InputError as exc:
        return [*out, f"record {key}: cannot re-validate: {exc}"]
    if not rep.valid:
        out.append(f"record {key}: validated but its stored waypoints fail re-validation "
                   f"(collision_cells={rep.collision_cells}, out_of_bounds_cells="
                   f"{rep.out_of_bounds_cells}, invalid_segments={rep.invalid_segments}, "
                   f"goal_mismatches={rep.goal_mismatches})")
    elif row["path_length"] is None or not math.isclose(rep.path_length, row["path_length"],
                                                        rel_tol=1e-6, abs_tol=1e-6):
        out.append(f"record {key}: path_length {row['path_length']} differs from its stored "
                   f"waypoints ({rep.path_length:.6f})")
    return out


def _row_problems(manifest: Manifest, run: RunSpec, row: dict) -> list[str]:
    key, out = row["run_key"], []
    bad = [f for f in _IDENTITY_CHECK if row[f] != getattr(run, f)]
    if bad:
        out.append(f"record {key}: {', '.join(bad)} do(es) not match the manifest's run")
    if row["status"] not in STATUSES:
        out.append(f"record {key}: unknown status '{row['status']}'")
    wall = row["wall_time_s"]
    if (row["status"] == STATUS_OK and _bad_time(wall)) or (wall is not None and wall < 0):
        out.append(f"record {key}: invalid wall_time_s {wall} on a '{row['status']}' row")
    ceiling, resident = row["node_ceiling"], row["nodes_resident_max"]
    if ceiling is not None and resident is not None and resident > ceiling:
        out.append(f"record {key}: ceiling violation, nodes_resident_max {resident} > "
                   f"node_ceiling {ceiling}")
    if row["validated"]:
        out.extend(_validated_problems(manifest, run, row))
    return out


def check_results(manifest: Manifest, results_dir: str | Path) -> list[str]:
    """Problems with an experiment's records (empty when complete and consistent)."""
    out_dir = records_dir(results_dir, manifest.experiment)
    expected = {r.run_key: r for r in manifest.runs}
    rows: list[dict] = []
    for path in part_files(out_dir):
        for row in read_part(path, _CHECK_COLUMNS).to_pylist():
            row["_part"] = path.name
            rows.append(row)
    problems = _key_problems(expected, rows)
    for row in rows:
        run = expected.get(row["run_key"])
        if run is not None:
            problems.extend(_row_problems(manifest, run, row))
    stale = sorted(p.name for p in out_dir.glob(".part-*.tmp")) if out_dir.is_dir() else []
    if stale:
        problems.append(f"temp files left by an interrupted writer: {_listed(stale)}")
    return problems
