"""The results check: an experiment's records against its manifest (`mira validate`).

Plain check (every record, cost bounded by today's): unreadable or foreign part files (one
problem each, with the way out), missing, duplicated or unknown keys, identities that differ
from the manifest's run, bad statuses, times and ceilings; the derived fields recomputed from
the record's own columns and the manifest's protocol (`par2_s`, each successful leg's
`leg_length` and the total `path_length` from the stored waypoints, `reference_length` from
`leg_reference_length`, `ref_ratio`); and the stored waypoints of every `ok` record (validated
or not) validated again on the manifest's map, the same per-map-version validation
`evaluate_mission` ran, with the `validated` flag and the validator's stored fields compared.

Deep check (`deep=True`, `mira validate --deep`): additionally every other record's
waypoints (failed and timed-out runs too) re-validated and its validator fields and
`validated` flag compared, and every leg's A* reference length recomputed (once per mission
and map version) and compared with `leg_reference_length`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from mira.campaign.spec import RUN_IDENTITY, RunSpec
from mira.errors import InputError
from mira.evaluate.mission import map_versions, validate_by_map_version
from mira.evaluate.reference import reference_legs
from mira.planners.base import STATUS_ERROR, STATUS_OK, STATUSES
from mira.records.parts import (
    UnreadablePart,
    part_columns,
    part_files,
    read_part,
    results_layout_problem,
)
from mira.records.schema import VALIDATION_FIELDS, finite_or_none, records_dir
from mira.run.one import run_inputs
from mira.util.protocol import is_validated, par2, within_ceiling
from mira.validate.validator import ValidationReport

if TYPE_CHECKING:
    from mira.campaign.manifest import Manifest

_CHECK_COLUMNS = ["run_key", *RUN_IDENTITY, "status", "validated", "wall_time_s", "par2_s",
                  "node_ceiling", "nodes_resident_max", "path_length", "reference_length",
                  "ref_ratio", "waypoints", "leg_success", "leg_length", "leg_reference_length",
                  *VALIDATION_FIELDS, "min_clearance"]
MAX_LISTED = 10
REL_TOL = 1e-9
"""Relative tolerance of a recomputed derived field (float summation order aside, exact)."""
_ABS_TOL = 1e-12


def revalidate(manifest: Manifest, run: RunSpec, waypoints: Sequence[object]
               ) -> ValidationReport:
    """Validate stored waypoints again on the manifest's map (closed map from the closure on)."""
    fmap, poses, updates = run_inputs(manifest, run)
    legs = [np.asarray(leg, dtype=np.int64).reshape(-1, 2) for leg in waypoints]
    return validate_by_map_version(fmap.grid, poses, legs, updates)


def reference_lengths(manifest: Manifest, run: RunSpec) -> list[float | None]:
    """The run's A* reference leg lengths recomputed, each on the map version of its leg
    (None where a leg is unreachable), as `leg_reference_length` stores them."""
    fmap, poses, updates = run_inputs(manifest, run)
    if not updates:
        legs = reference_legs(fmap.grid, poses)
    else:
        legs = []
        for a, b, grid in map_versions(fmap.grid, len(poses) - 1, updates):
            legs.extend(reference_legs(grid, poses[a:b + 1]))
    return [finite_or_none(leg.length) for leg in legs]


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
                        f"{_listed(unknown)} (an older manifest's, e.g. a plug-in's previous "
                        "version? `mira repair EXP` moves them to results/EXP/superseded/)")
    return problems


def _bad_time(x: float | None) -> bool:
    return x is None or not math.isfinite(x) or x < 0


def _same(stored: float | None, recomputed: float | None) -> bool:
    """Equal within REL_TOL (both None counts as equal; None and a number do not)."""
    if stored is None or recomputed is None:
        return stored is None and recomputed is None
    return math.isclose(stored, recomputed, rel_tol=REL_TOL, abs_tol=_ABS_TOL)


def _fmt(x: float | None) -> str:
    return "null" if x is None else f"{x:.9g}"


def polyline_length(leg: object) -> float:
    """Euclidean length of a stored leg (list of [row, col])."""
    pts = np.asarray(leg, dtype=float).reshape(-1, 2)
    if len(pts) < 2:
        return 0.0
    return float(np.hypot(*np.diff(pts, axis=0).T).sum())


class _Derived:
    """Derived-field mismatches, collected per field (one problem line per field)."""

    FIELDS = ("par2_s", "leg_length", "path_length", "reference_length", "ref_ratio")
    INPUTS = {"par2_s": ("par2_s", "wall_time_s", "validated"),
              "leg_length": ("leg_length", "leg_success", "waypoints"),
              "path_length": ("path_length", "leg_success", "waypoints"),
              "reference_length": ("reference_length", "leg_reference_length"),
              "ref_ratio": ("ref_ratio", "reference_length", "leg_success", "waypoints")}
    """The columns each recomputation reads (skipped for an older part lacking one)."""
    WHAT = {"par2_s": "differ from par2(wall_time_s, validated) with the protocol's deadline "
                      "and factor",
            "leg_length": "have a successful leg whose leg_length differs from its stored "
                          "waypoints",
            "path_length": "differ from the sum of the successful legs' lengths (stored "
                           "waypoints)",
            "reference_length": "differ from the sum of leg_reference_length",
            "ref_ratio": "differ from path_length / reference_length"}

    def __init__(self) -> None:
        self.found: dict[str, list[str]] = {f: [] for f in self.FIELDS}

    def add(self, field: str, row: dict, stored: float | None, recomputed: float | None,
            extra: str = "") -> None:
        if any(c in row["_absent"] for c in self.INPUTS[field]):
            return
        key = row["run_key"]
        self.found[field].append(f"{key} ({extra}stored {_fmt(stored)}, recomputed "
                                 f"{_fmt(recomputed)})")

    def problems(self) -> list[str]:
        return [f"{field}: {len(items)} record(s) {self.WHAT[field]}: {_listed(items)}"
                for field, items in self.found.items() if items]


def _derived_checks(manifest: Manifest, row: dict, out: _Derived) -> None:
    """Recompute par2_s, leg and path lengths, reference_length and ref_ratio of one row."""
    proto = manifest.protocol
    wall = row["wall_time_s"]
    expected_par2 = finite_or_none(par2(math.nan if wall is None else wall, row["validated"],
                                        proto.deadline_s, proto.par_factor))
    if expected_par2 is not None and not _same(row["par2_s"], expected_par2):
        out.add("par2_s", row, row["par2_s"], expected_par2)
    if row["status"] == STATUS_ERROR:
        return
    success = row["leg_success"] or []
    waypoints = row["waypoints"] or []
    stored_legs = row["leg_length"] or []
    total, first_bad = 0.0, None
    for j, ok in enumerate(success):
        if not ok:
            continue
        length = polyline_length(waypoints[j]) if j < len(waypoints) else 0.0
        total += length
        stored = stored_legs[j] if j < len(stored_legs) else None
        if first_bad is None and not _same(stored, length):
            first_bad = (j, stored, length)
    if first_bad is not None:
        j, stored, length = first_bad
        out.add("leg_length", row, stored, length, f"leg {j + 1}: ")
    if not _same(row["path_length"], total):
        out.add("path_length", row, row["path_length"], total)
    refs = row["leg_reference_length"] or []
    ref_total = (finite_or_none(sum(refs)) if refs and all(r is not None for r in refs)
                 else None)
    if not _same(row["reference_length"], ref_total):
        out.add("reference_length", row, row["reference_length"], ref_total)
    ref = row["reference_length"]
    ratio = (total / ref if row["status"] == STATUS_OK and ref is not None and ref > 0
             else None)
    if not _same(row["ref_ratio"], finite_or_none(ratio)):
        out.add("ref_ratio", row, row["ref_ratio"], finite_or_none(ratio))


def _stored_validation_problems(key: str, row: dict, rep: ValidationReport) -> list[str]:
    """The validator fields a record stores against the re-validation of its waypoints."""
    diff = [f"{name} {row[name]} vs {getattr(rep, name)}" for name in VALIDATION_FIELDS
            if name not in row["_absent"] and row[name] != getattr(rep, name)]
    if "min_clearance" not in row["_absent"] and not _same(row["min_clearance"],
                                                           rep.min_clearance):
        diff.append(f"min_clearance {_fmt(row['min_clearance'])} vs {_fmt(rep.min_clearance)}")
    if not diff:
        return []
    return [f"record {key}: stored validator fields differ from re-validating its waypoints "
            f"(stored vs recomputed: {', '.join(diff)})"]


def _revalidation_problems(manifest: Manifest, run: RunSpec, row: dict) -> list[str]:
    """Re-validate one record's stored waypoints; its `validated` flag and validator fields
    must follow (validated = ok, valid, within the deadline and the ceiling)."""
    key, out = row["run_key"], []
    wall, deadline = row["wall_time_s"], manifest.protocol.deadline_s
    if row["validated"] and row["status"] != STATUS_OK:
        out.append(f"record {key}: validated but status is '{row['status']}'")
    if row["validated"] and not _bad_time(wall) and wall > deadline:
        out.append(f"record {key}: validated but wall_time_s {wall:.3f} exceeds the deadline "
                   f"{deadline:g} s")
    try:
        rep = revalidate(manifest, run, row["waypoints"] or [])
    except InputError as exc:
        return [*out, f"record {key}: cannot re-validate: {exc}"]
    if row["validated"] and not rep.valid:
        out.append(f"record {key}: validated but its stored waypoints fail re-validation "
                   f"(collision_cells={rep.collision_cells}, out_of_bounds_cells="
                   f"{rep.out_of_bounds_cells}, invalid_segments={rep.invalid_segments}, "
                   f"goal_mismatches={rep.goal_mismatches})")
    should = not _bad_time(wall) and is_validated(
        row["status"] == STATUS_OK, rep.valid, wall, deadline,
        within_ceiling(row["nodes_resident_max"], row["node_ceiling"]))
    if should and not row["validated"] and "validated" not in row["_absent"]:
        out.append(f"record {key}: not validated, but its status is ok and its stored "
                   "waypoints pass re-validation within the deadline and the ceiling")
    return out + _stored_validation_problems(key, row, rep)


def _reference_problems(manifest: Manifest, run: RunSpec, row: dict) -> list[str]:
    """--deep: leg_reference_length against the A* reference recomputed on the manifest."""
    key = row["run_key"]
    if "leg_reference_length" in row["_absent"]:
        return []
    try:
        legs = reference_lengths(manifest, run)
    except InputError as exc:
        return [f"record {key}: cannot recompute the reference: {exc}"]
    stored = list(row["leg_reference_length"] or [])
    bad = [j + 1 for j in range(max(len(legs), len(stored)))
           if not _same(stored[j] if j < len(stored) else None,
                        legs[j] if j < len(legs) else None)]
    if not bad:
        return []
    return [f"record {key}: leg_reference_length differs from the recomputed A* reference "
            f"on leg(s) {', '.join(map(str, bad[:MAX_LISTED]))}"]


def _row_problems(manifest: Manifest, run: RunSpec, row: dict, deep: bool) -> list[str]:
    key, out = row["run_key"], []
    bad = [f for f in RUN_IDENTITY if row[f] != getattr(run, f)]
    if bad:
        out.append(f"record {key}: {', '.join(bad)} do(es) not match the manifest's run")
    if row["status"] not in STATUSES:
        out.append(f"record {key}: unknown status '{row['status']}'")
    wall = row["wall_time_s"]
    if (row["status"] == STATUS_OK and _bad_time(wall)) or (wall is not None and wall < 0):
        out.append(f"record {key}: invalid wall_time_s {wall} on a '{row['status']}' row")
    ceiling, resident = row["node_ceiling"], row["nodes_resident_max"]
    if resident is not None and not within_ceiling(resident, ceiling):
        out.append(f"record {key}: ceiling violation, nodes_resident_max {resident} > "
                   f"node_ceiling {ceiling}")
    if row["status"] == STATUS_ERROR:
        if row["validated"]:
            out.append(f"record {key}: validated but status is '{STATUS_ERROR}'")
        if deep and any(len(leg or []) for leg in row["waypoints"] or []):
            out.append(f"record {key}: an error record carries waypoints")
        return out
    if row["validated"] or row["status"] == STATUS_OK or deep:
        out.extend(_revalidation_problems(manifest, run, row))
    if deep:
        out.extend(_reference_problems(manifest, run, row))
    return out


def check_results(manifest: Manifest, results_dir: str | Path, *, deep: bool = False
                  ) -> list[str]:
    """Problems with an experiment's records (empty when complete and consistent).

    `deep` re-validates every record's waypoints (not only the `ok` ones) and recomputes
    every A* reference length (see the module docstring).
    """
    layout = results_layout_problem(results_dir, manifest.experiment)
    if layout:
        return [layout]
    out_dir = records_dir(results_dir, manifest.experiment)
    expected = {r.run_key: r for r in manifest.runs}
    rows: list[dict] = []
    unreadable: list[str] = []
    for path in part_files(out_dir):
        try:
            table = read_part(path).select(_CHECK_COLUMNS)
        except UnreadablePart as exc:
            unreadable.append(str(exc))
            continue
        absent = frozenset(_CHECK_COLUMNS) - set(part_columns(path))
        for row in table.to_pylist():
            row["_part"], row["_absent"] = path.name, absent
            rows.append(row)
    problems = unreadable + _key_problems(expected, rows)
    derived = _Derived()
    for row in rows:
        run = expected.get(row["run_key"])
        if run is not None:
            problems.extend(_row_problems(manifest, run, row, deep))
            _derived_checks(manifest, row, derived)
    problems.extend(derived.problems())
    stale = sorted(p.name for p in out_dir.glob(".part-*.tmp")) if out_dir.is_dir() else []
    if stale:
        problems.append(f"temp files left by an interrupted writer: {_listed(stale)}")
    return problems
