"""`freeze`: build a design's maps and missions, check the result as `mira validate` would,
then write the Parquet tables atomically and manifest.yaml last.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import numpy as np

from mira.campaign.manifest.content_checks import _content_problems, _few
from mira.campaign.manifest.encode import (
    _manifest_doc,
    _manifest_text,
    _maps_table,
    _missions_table,
    _parquet_bytes,
    _runs_table,
    _sha256,
)
from mira.campaign.manifest.layout import (
    ERROR,
    MANIFEST_FILE,
    MAPS_FILE,
    MISSIONS_FILE,
    RUNS_FILE,
    FrozenMap,
    FrozenMission,
)
from mira.campaign.manifest.read import _decode
from mira.campaign.spec import Design, MapSpec, MissionSpec
from mira.errors import InputError
from mira.grid.families import closure_keep_out, generate_map
from mira.grid.map_files import load_closures, load_grid
from mira.grid.missions import generate_mission
from mira.grid.occupancy import OccupancyGrid
from mira.util.atomic import write_atomic, write_text_atomic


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
    """Draw one mission on its built map, avoiding the closure keep-out cells (a scenario
    mission keeps its given poses)."""
    grid, _, keep_out = built
    if spec.poses is not None:
        poses = np.array(spec.poses, dtype=np.int64).reshape(-1, 2)
        poses.setflags(write=False)
        return FrozenMission(spec.mission_id, spec.map_id, spec.pattern, int(spec.n_targets),
                             int(spec.seed), poses, float(spec.clearance),
                             float(spec.min_separation), spec.bucket, spec.optimum, spec.source)
    try:
        mission = generate_mission(grid, spec.pattern, spec.n_targets, spec.seed,
                                   clearance=spec.clearance, min_separation=spec.min_separation,
                                   keep_out=keep_out)
    except InputError as exc:
        raise type(exc)(f"mission '{spec.mission_id}' on map '{spec.map_id}': {exc}") from exc
    return FrozenMission(spec.mission_id, spec.map_id, spec.pattern, int(spec.n_targets),
                         int(spec.seed), mission.poses, float(spec.clearance),
                         float(spec.min_separation))


def _write(out_dir: Path, blobs: dict[str, bytes], text: str) -> None:
    """Write the tables atomically, then manifest.yaml; drop an old manifest.yaml first."""
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / MANIFEST_FILE).unlink(missing_ok=True)
    for name, blob in blobs.items():
        write_atomic(out_dir / name, lambda tmp, b=blob: tmp.write_bytes(b))
    write_text_atomic(out_dir / MANIFEST_FILE, text)
