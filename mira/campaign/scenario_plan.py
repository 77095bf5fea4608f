"""Missions from Moving AI scenario files: the `missions: {scenarios: ...}` section of a
definition, parsed into a `ScenarioPlan`, and its missions.

```yaml
missions:
  scenarios:
    - ../data/maps/movingai/game-dao/den312d.map.scen      # paired by the map it names
    - {path: ../maps/x-even-1.scen, map: x, buckets: [2, 5]}  # explicit map id, own buckets
  buckets: [10, 20]     # default for every file (omitted: every bucket)
  per_bucket: 2         # the first N lines of each bucket, in file order (omitted: all)
```

Every selected line becomes a one-target mission (start, then goal) with the file's bucket and
optimal length; a file is checked against its paired map (`mira.grid.scenarios`) when the
definition is loaded.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Any

from mira.campaign.field_checks import _at, _Ctx, _int, _items, _mapping, _show, _text, _unique
from mira.campaign.spec import SCENARIO_PATTERN, MapSpec, MissionSpec
from mira.grid.scenarios import ScenarioLine, load_scenario, read_scenario, select_lines

_KEYS = ("scenarios", "buckets", "per_bucket")
_SOURCE_KEYS = ("path", "map", "buckets")


@dataclass(frozen=True)
class ScenarioSource:
    """One scenario file of a definition: its path, paired map and the lines selected."""

    path: str
    """Relative to the definition file (POSIX separators)."""
    map_id: str
    label: str
    """The mission-id part naming the file on its map (`scen`, `even-1`, ...)."""
    lines: tuple[ScenarioLine, ...]


@dataclass(frozen=True)
class ScenarioPlan:
    """Missions from scenario files: the files and the buckets and lines each contributes."""

    sources: tuple[ScenarioSource, ...]
    buckets: tuple[int, ...] | None = None
    per_bucket: int | None = None

    patterns: tuple[str, ...] = (SCENARIO_PATTERN,)
    n_targets: tuple[int, ...] = (1,)

    @property
    def n_missions(self) -> int:
        """Lines selected over every file."""
        return sum(len(s.lines) for s in self.sources)

    def missions(self, map_id: str) -> list[MissionSpec]:
        """The missions on one map: its files in the order listed, lines in selection order."""
        return [scenario_mission(src, line) for src in self.sources if src.map_id == map_id
                for line in src.lines]


def scenario_mission(src: ScenarioSource, line: ScenarioLine) -> MissionSpec:
    """One selected line as a one-target mission."""
    return MissionSpec(
        mission_id=f"{src.map_id}-{src.label}-l{line.line}", map_id=src.map_id,
        pattern=SCENARIO_PATTERN, n_targets=1, seed=0, clearance=0.0, min_separation=0.0,
        poses=(line.start, line.goal), bucket=line.bucket, optimum=line.optimum,
        source=f"{src.path}:{line.line}")


def _label(scen_path: str, map_path: str) -> str:
    """`den312d.map.scen` on den312d.map -> `scen`; `den312d-even-1.scen` -> `even-1`."""
    name = PurePosixPath(scen_path).name.removesuffix(".scen").removesuffix(".map")
    stem = PurePosixPath(map_path).name.removesuffix(".map")
    rest = name[len(stem):].lstrip("-_.") if name.startswith(stem) else name
    return rest or "scen"


def _buckets(ctx: _Ctx, value: Any, where: str) -> tuple[int, ...] | None:
    if value is None:
        return None
    items = _items(ctx, value, where)
    return _unique(ctx, [_int(ctx, b, _at(where, i), 0) for i, b in enumerate(items)], where)


def _paired_map(ctx: _Ctx, doc: dict, where: str, full: Path,
                maps: tuple[MapSpec, ...]) -> MapSpec:
    """The map a file is paired with: `map:` (an id), else the file map its first line names."""
    files = [m for m in maps if m.path is not None]
    if "map" in doc:
        map_id = _text(ctx, doc["map"], _at(where, "map"))
        for m in maps:
            if m.map_id == map_id:
                if m.path is None:
                    ctx.fail(_at(where, "map"), f"map '{map_id}' is generated; a scenario "
                             "needs a map listed under maps.files")
                return m
        ctx.fail(_at(where, "map"), f"unknown map id {_show(map_id)} (allowed: "
                 f"{', '.join(m.map_id for m in files) or 'no files: maps'})")
    scen = ctx.wrap(_at(where, "path"), lambda: read_scenario(full))
    named = PurePosixPath(scen.lines[0].map_name.replace("\\", "/")).name
    for m in files:
        if PurePosixPath(m.path).name == named:
            return m
    ctx.fail(where, f"{full}: line {scen.lines[0].line}: field 'map': names {named!r}, which "
             f"is not among maps.files (allowed: "
             f"{', '.join(PurePosixPath(m.path).name for m in files) or 'none'}; or give "
             "`map: <id>`)")


def _source(ctx: _Ctx, value: Any, where: str, maps: tuple[MapSpec, ...],
            buckets: tuple[int, ...] | None, per_bucket: int | None) -> ScenarioSource:
    doc = _mapping(ctx, value, where, _SOURCE_KEYS, ("path",)) if isinstance(value, dict) \
        else {"path": value}
    rel = _text(ctx, doc["path"], _at(where, "path"))
    full = ctx.path.parent / rel
    if not full.is_file():
        ctx.fail(_at(where, "path"), f"scenario file '{full}' does not exist")
    spec = _paired_map(ctx, doc, where, full, maps)
    grid = ctx.grids[spec.map_id]
    scen = ctx.wrap(where, lambda: load_scenario(full, grid.free, spec.path))
    own = _buckets(ctx, doc["buckets"], _at(where, "buckets")) if "buckets" in doc else buckets
    lines = ctx.wrap(where, lambda: select_lines(scen, own, per_bucket))
    return ScenarioSource(PurePosixPath(Path(rel).as_posix()).as_posix(), spec.map_id,
                          _label(rel, spec.path), tuple(lines))


def parse_scenarios(ctx: _Ctx, value: dict, maps: tuple[MapSpec, ...]) -> ScenarioPlan:
    """missions: scenarios (required), buckets, per_bucket; every file map gets a file."""
    w = "missions"
    doc = _mapping(ctx, value, w, _KEYS, ("scenarios",))
    buckets = _buckets(ctx, doc.get("buckets"), _at(w, "buckets"))
    per_bucket = (_int(ctx, doc["per_bucket"], _at(w, "per_bucket"))
                  if doc.get("per_bucket") is not None else None)
    items = _items(ctx, doc["scenarios"], _at(w, "scenarios"))
    sources = [_source(ctx, v, _at(_at(w, "scenarios"), i), maps, buckets, per_bucket)
               for i, v in enumerate(items)]
    seen: dict[tuple[str, str], int] = {}
    for i, src in enumerate(sources):
        j = seen.setdefault((src.map_id, src.label), i)
        if j != i:
            ctx.fail(_at(_at(w, "scenarios"), i), f"gives the same mission ids as scenarios[{j}] "
                     f"(map '{src.map_id}', '{src.label}'): list each file once")
    used = {s.map_id for s in sources}
    for m in maps:
        if m.map_id not in used:
            ctx.fail("maps", f"map '{m.map_id}' has no scenario file under missions.scenarios "
                             "(a scenario campaign takes every mission from its files)")
    return ScenarioPlan(tuple(sources), buckets, per_bucket)
