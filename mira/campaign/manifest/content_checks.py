"""The checks of a decoded manifest: duplicate ids, run keys against their fields, dangling
references, counts and summary, mission poses on their maps, seeds per unit, generator version
and, when a design is given, differences from it. Each returns a list of `Problem`s.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Iterable

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from mira.campaign.manifest.encode import _canonical_json, _summary
from mira.campaign.manifest.layout import (
    COUNT,
    DESIGN,
    DUPLICATE,
    GENERATOR,
    GENERATOR_VERSION,
    MALFORMED,
    MANIFEST_FILE,
    MAPS_FILE,
    MISSIONS_FILE,
    POSE_BOUNDS,
    POSE_CLOSURE,
    POSE_COUNT,
    POSE_OBSTACLE,
    POSE_UNREACHABLE,
    RUN_KEY,
    RUNS_FILE,
    SEEDS,
    UNIT_FIELDS,
    UNKNOWN_REF,
    WARNING,
    FrozenMap,
    Problem,
)
from mira.campaign.manifest.read import _Contents, _protocol
from mira.campaign.spec import Design, MapSpec, MissionSpec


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
    problems += _plugin_version_problems(c, design)
    changed = [s.map_id for s in design.maps
               if s.map_id in c.maps and c.maps[s.map_id].spec != _json_roundtrip(s)]
    changed += [s.mission_id for s in design.missions if _mission_changed(c, s)]
    if changed:
        problems.append(Problem(DESIGN, f"{c.directory}: maps or missions changed since "
                                        f"freezing: {_few(changed)}"))
    return problems


def _plugin_version_problems(c: _Contents, design: Design) -> list[Problem]:
    """Plug-ins whose identity (version) differs between the manifest and the design."""
    frozen = {(r.algorithm, r.plugin) for r in c.runs if r.plugin}
    now = {(r.algorithm, r.plugin) for r in design.runs if r.plugin}
    names = sorted({n for n, _ in frozen ^ now})
    if not names:
        return []
    return [Problem(DESIGN, f"{c.path(RUNS_FILE)}: plug-in {', '.join(names)} changed since "
                            "freezing (a new version has new run keys): freeze the experiment "
                            "again")]


def _json_roundtrip(spec: MapSpec) -> MapSpec:
    """The spec as the manifest stores it (params through canonical JSON)."""
    return MapSpec(**json.loads(_canonical_json(dataclasses.asdict(spec), spec.map_id)))


def _mission_changed(c: _Contents, spec: MissionSpec) -> bool:
    """True when a frozen mission was drawn from different settings than `spec`."""
    m = c.missions.get(spec.mission_id)
    if m is None:
        return False
    if spec.poses is not None and (m.poses.tolist() != [list(p) for p in spec.poses]
                                   or (m.bucket, m.optimum, m.source)
                                   != (spec.bucket, spec.optimum, spec.source)):
        return True
    return (m.map_id, m.pattern, m.n_targets, m.seed, m.clearance,
            m.min_separation) != (spec.map_id, spec.pattern, spec.n_targets,
                                  spec.seed, spec.clearance, spec.min_separation)
