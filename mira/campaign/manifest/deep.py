"""`deep_problems` (`mira validate --deep`): every frozen map and mission rebuilt from its
spec and compared by content, so a consistent forgery (an edited grid or a moved pose with
every digest and hash updated) is caught.

Generated maps are regenerated (`mira.grid.families.generate_map` from the frozen MapSpec),
`files:` maps re-read from their source path (relative to the experiment file), and every
mission redrawn (`mira.grid.missions.generate_mission`) on the rebuilt map, exactly as
`freeze` built them; the grid digest, resolution, closure events and poses must match.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from mira.campaign.manifest.freezing import _build_map, _draw_mission
from mira.campaign.manifest.layout import (
    MAPS_FILE,
    MISSIONS_FILE,
    REGENERATED,
    FrozenMap,
    FrozenMission,
    Manifest,
    Problem,
)
from mira.campaign.spec import MissionSpec
from mira.errors import InputError
from mira.grid.scenarios import check_scenario, read_scenario


def _source(fmap: FrozenMap) -> str:
    """How a map is rebuilt, for messages."""
    spec = fmap.spec
    if spec.path is not None:
        return f"re-read from its file '{spec.path}'"
    return f"regenerated from its spec ({spec.family}, seed {spec.seed})"


def _map_differences(fmap: FrozenMap, built: tuple) -> list[str]:
    """What differs between a frozen map and the map rebuilt from its spec."""
    grid, closures, _ = built
    frozen = fmap.grid
    out = []
    if grid.shape != frozen.shape:
        out.append(f"size {frozen.height}x{frozen.width} vs {grid.height}x{grid.width}")
    elif grid.digest() != frozen.digest():
        cells = int((grid.free != frozen.free).sum())
        out.append(f"grid digest {frozen.digest()[:12]}... vs {grid.digest()[:12]}... "
                   f"({cells} cell(s) differ)")
    stored = frozen.meta.get("digest")
    if stored is not None and stored != grid.digest() and stored != frozen.digest():
        out.append(f"digest column {stored[:12]}... vs {grid.digest()[:12]}...")
    a, b = frozen.resolution, grid.resolution
    if (a is None) != (b is None) or (a is not None and not math.isclose(a, b)):
        out.append(f"resolution {a} vs {b}")
    if sorted(fmap.closures) != sorted(closures):
        out.append(f"closure events {sorted(fmap.closures)} vs {sorted(closures)}")
    else:
        changed = [e for e in closures if not np.array_equal(
            np.asarray(fmap.closures[e]).reshape(-1, 2),
            np.asarray(closures[e], dtype=np.int64).reshape(-1, 2))]
        if changed:
            out.append(f"cells of closure event(s) {', '.join(changed)}")
    return out


def _pose_differences(frozen: np.ndarray, drawn: np.ndarray) -> str | None:
    """The first differing pose (None when the pose lists are equal)."""
    if np.array_equal(frozen, drawn):
        return None
    if frozen.shape != drawn.shape:
        return f"{len(frozen)} poses vs {len(drawn)} redrawn"
    i = int(np.flatnonzero((frozen != drawn).any(axis=1))[0])
    return (f"pose {i} is ({frozen[i][0]},{frozen[i][1]}), redrawn "
            f"({drawn[i][0]},{drawn[i][1]})")


def _mission_spec(mission: FrozenMission, fmap: FrozenMap, built: tuple,
                  source_dir: Path | None) -> MissionSpec:
    """The spec a frozen mission is rebuilt from: its drawing settings, or for a scenario
    mission its line re-read from the scenario file (and checked against the rebuilt map)."""
    if mission.source is None:
        return MissionSpec(mission.mission_id, mission.map_id, mission.pattern,
                           mission.n_targets, mission.seed, mission.clearance,
                           mission.min_separation)
    if source_dir is None or fmap.spec.path is None:
        raise InputError(f"scenario '{mission.source}' needs its definition's folder and a "
                         "map file")
    rel, _, number = mission.source.rpartition(":")
    scen = read_scenario(Path(source_dir) / rel)
    check_scenario(scen, built[0].free, fmap.spec.path)
    line = scen.line(int(number))
    return dataclasses.replace(scenario_spec(mission), poses=(line.start, line.goal),
                               bucket=line.bucket, optimum=line.optimum)


def scenario_spec(mission: FrozenMission) -> MissionSpec:
    """A frozen scenario mission as its MissionSpec (poses, bucket and optimum as frozen)."""
    return MissionSpec(mission.mission_id, mission.map_id, mission.pattern, mission.n_targets,
                       mission.seed, mission.clearance, mission.min_separation,
                       tuple(tuple(int(v) for v in p) for p in mission.poses), mission.bucket,
                       mission.optimum, mission.source)


def deep_problems(manifest: Manifest, source_dir: Path | None) -> list[Problem]:
    """Every map and mission of a loaded manifest rebuilt from its spec and compared by content.

    `source_dir` is the experiment file's folder (`files:` paths are relative to it). Each
    mismatch, or a map or mission that cannot be rebuilt, is one error naming it.
    """
    maps_path = Path(manifest.directory) / MAPS_FILE
    missions_path = Path(manifest.directory) / MISSIONS_FILE
    problems: list[Problem] = []
    built: dict[str, tuple] = {}
    for map_id, fmap in manifest.maps.items():
        try:
            built[map_id] = _build_map(fmap.spec, source_dir)
        except (InputError, OSError, ValueError, TypeError) as exc:
            problems.append(Problem(REGENERATED, f"{maps_path}: map '{map_id}' cannot be "
                                                 f"rebuilt from its spec: {exc}"))
            continue
        diff = _map_differences(fmap, built[map_id])
        if diff:
            problems.append(Problem(REGENERATED, f"{maps_path}: map '{map_id}' differs from "
                                                 f"the map {_source(fmap)}: {'; '.join(diff)}"))
    for mission in manifest.missions.values():
        if mission.map_id not in built:
            continue
        where = f"{missions_path}: mission '{mission.mission_id}' on map '{mission.map_id}'"
        try:
            spec = _mission_spec(mission, manifest.maps[mission.map_id], built[mission.map_id],
                                 source_dir)
            drawn = _draw_mission(spec, built[mission.map_id])
        except (InputError, ValueError, TypeError) as exc:
            problems.append(Problem(REGENERATED, f"{where} cannot be redrawn from its spec: "
                                                 f"{exc}"))
            continue
        diff = _pose_differences(np.asarray(mission.poses), np.asarray(drawn.poses))
        if diff is None and (mission.bucket, mission.optimum) != (drawn.bucket, drawn.optimum):
            diff = (f"bucket {mission.bucket}, optimum {mission.optimum} vs {drawn.bucket}, "
                    f"{drawn.optimum} in the file")
        if diff:
            problems.append(Problem(REGENERATED, f"{where} differs from the mission redrawn "
                                                 f"from its spec ({mission.pattern}, seed "
                                                 f"{mission.seed}): {diff}"))
    return problems
