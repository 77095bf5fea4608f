"""Experiment definitions (`experiments/*.yaml`): parse and validate one into a `Definition`.

A definition names the maps, the missions drawn on them, the planner seeds, the algorithms
(with profile and parameter overrides: `mira.campaign.algorithms`) and the varied factor as a
list of labelled conditions. `load_definition` reads and validates one without expanding it;
`mira.campaign.expand` turns it into a `Design`. The schema is documented in
`experiments/README.md`. Every problem is an `InputError` naming the file and the field path
(`experiments/exp3.yaml: conditions[2].node_ceiling: ...`); the field checks and the YAML
reader are in `mira.campaign.field_checks`, the range of every numeric field in
`mira.campaign.bounds`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from numbers import Real
from pathlib import Path
from typing import Any

from mira.campaign.algorithms import AlgorithmEntry, _check_entries, _parse_entries, _with_overrides
from mira.campaign.bounds import INT64_MAX, bound
from mira.campaign.field_checks import (
    _at,
    _bounded,
    _Ctx,
    _items,
    _mapping,
    _read_yaml,
    _seeds,
    _show,
    _text,
    _unique,
)
from mira.campaign.scenario_plan import ScenarioPlan, parse_scenarios
from mira.campaign.spec import (
    LIMITS,
    SEQUENCE_MISSION,
    SEQUENCE_PATROL,
    Limits,
    MapSpec,
    Protocol,
)
from mira.errors import InputError
from mira.grid.families import generate_map, get_family, make_params
from mira.grid.missions import PATTERNS
from mira.util.folders import EXPERIMENTS_DIR
from mira.util.numbers import is_int

DEFAULT_DIR = EXPERIMENTS_DIR
DEFAULT_SIZE = (96, 128)

_TOP_KEYS = ("title", "factor", "notes", "runtime", "limits", "analysis", "protocol", "maps",
             "missions",
             "seeds", "algorithms", "sequence", "conditions")
_TOP_REQUIRED = ("title", "factor", "protocol", "maps", "missions", "seeds", "conditions")
_PROTOCOL_KEYS = ("deadline_s", "par_factor", "seeds_per_unit", "resamples")
_MAPS_KEYS = ("size", "families", "files")
_FAMILY_KEYS = ("seeds", "params")
_FILE_KEYS = ("path", "id", "family")
_MISSION_KEYS = ("patterns", "n_targets", "per_map", "seed_base", "clearance",
                 "min_separation")
_SEQUENCE_KEYS = ("kind", "epochs")
_CONDITION_KEYS = ("label", "notes", "node_ceiling", "n_targets", "pattern", "closure",
                   "algorithms", "overrides", "seeds")
_CLOSURE_KEYS = ("event", "before_leg")


# ------------------------------------------------------------------------ parsed definition


@dataclass(frozen=True)
class MissionPlan:
    """How missions are drawn: per map, every pattern x target count, `per_map` missions each."""

    patterns: tuple[str, ...]
    n_targets: tuple[int, ...]
    per_map: int
    seed_base: int = 0
    clearance: float = 1.5
    min_separation: float = 6.0


@dataclass(frozen=True)
class Sequence:
    """The query sequence of a run: the mission's legs once, or a patrol repeated `epochs`."""

    kind: str = SEQUENCE_MISSION
    epochs: int = 1


@dataclass(frozen=True)
class Condition:
    """One level of the varied factor: mission filters, ceiling, closure, algorithms, seeds."""

    label: str
    algorithms: tuple[AlgorithmEntry, ...]
    seeds: tuple[int, ...]
    node_ceiling: int | None = None
    n_targets: int | None = None
    pattern: str | None = None
    closure: str | None = None
    closure_before_leg: int | None = None
    notes: str = ""


@dataclass(frozen=True)
class Definition:
    """A parsed and validated experiment definition (before expansion into run keys)."""

    name: str
    source: str
    title: str
    factor: str
    protocol: Protocol
    maps: tuple[MapSpec, ...]
    missions: MissionPlan | ScenarioPlan
    seeds: tuple[int, ...]
    sequence: Sequence
    conditions: tuple[Condition, ...]
    notes: str = ""
    runtime: str = ""
    """How long `mira run` took, as measured (free text, shown by `mira list`)."""
    limits: Limits = LIMITS
    """The size budget (campaign.spec.Limits), raised explicitly under `limits:`."""
    analysis: str = ""
    """Which paper analysis `mira analyze` applies (e.g. exp9 for a frozen-holdout-style
    study on one's own maps); empty: the one named like the file."""


# ------------------------------------------------------------------------- section parsers


def _parse_protocol(ctx: _Ctx, value: Any) -> Protocol:
    """protocol: deadline_s, par_factor (required), seeds_per_unit, resamples (optional)."""
    doc = _mapping(ctx, value, "protocol", _PROTOCOL_KEYS, ("deadline_s", "par_factor"))
    spu = doc.get("seeds_per_unit")
    return Protocol(
        deadline_s=_bounded(ctx, doc["deadline_s"], "protocol.deadline_s",
                            "protocol.deadline_s"),
        par_factor=_bounded(ctx, doc["par_factor"], "protocol.par_factor",
                            "protocol.par_factor"),
        seeds_per_unit=None if spu is None else _bounded(ctx, spu, "protocol.seeds_per_unit",
                                                         "protocol.seeds_per_unit"),
        resamples=_bounded(ctx, doc.get("resamples", Protocol.resamples), "protocol.resamples",
                           "protocol.resamples"),
    )


def _parse_size(ctx: _Ctx, value: Any, where: str) -> tuple[int, int]:
    """[height, width], each within bound `maps.size[]`, height x width within the budget."""
    if not isinstance(value, list) or len(value) != 2:
        ctx.fail(where, f"must be [height, width], each {bound('maps.size[]').describe(ctx.limits)}"
                        f", got {_show(value)}")
    h, w = (_bounded(ctx, value[i], _at(where, i), "maps.size[]") for i in (0, 1))
    if h * w > ctx.limits.map_cells:
        ctx.fail(where, f"{h} x {w} = {h * w:,d} cells is more than the limit of "
                        f"{ctx.limits.map_cells:,d} (raise limits.map_cells to allow it)")
    return h, w


def _family_maps(ctx: _Ctx, name: Any, value: Any, where: str,
                 size: tuple[int, int]) -> list[MapSpec]:
    """`family: [seeds]` or `family: {seeds: [...], params: {...}}` -> one MapSpec per seed."""
    ctx.wrap(where, lambda: get_family(name))
    doc = _mapping(ctx, value, where, _FAMILY_KEYS, ("seeds",)) if isinstance(value, dict) \
        else {"seeds": value}
    items = _items(ctx, doc["seeds"], _at(where, "seeds"))
    seeds = _unique(ctx, [_bounded(ctx, s, _at(_at(where, "seeds"), i), "maps.families.*.seeds[]")
                          for i, s in enumerate(items)], _at(where, "seeds"))
    raw = doc.get("params") or {}
    pwhere = _at(where, "params")
    if not isinstance(raw, dict):
        ctx.fail(pwhere, f"must be a mapping of parameter: value, got {_show(raw)}")
    for k, v in raw.items():
        if isinstance(v, Real) and not isinstance(v, bool):  # the family narrows the range
            _bounded(ctx, v, _at(pwhere, str(k)), "maps.families.*.params.*")
    params = ctx.wrap(pwhere, lambda: make_params(name, **{str(k): v for k, v in raw.items()}))
    ctx.wrap(pwhere, lambda: params.validate(*size))
    values = {k: getattr(params, k) for k in raw}
    return [MapSpec(map_id=f"{name}-s{s}", family=name, seed=s, height=size[0], width=size[1],
                    params=dict(values)) for s in seeds]


def _file_map(ctx: _Ctx, value: Any, where: str) -> MapSpec:
    """`path` or `{path, id, family}`: a map file relative to the experiment file."""
    from mira.grid.map_files import load_grid

    doc = _mapping(ctx, value, where, _FILE_KEYS, ("path",)) if isinstance(value, dict) \
        else {"path": value}
    rel = _text(ctx, doc["path"], _at(where, "path"))
    full = ctx.path.parent / rel
    if not full.is_file():
        ctx.fail(_at(where, "path"), f"map file '{full}' does not exist")
    grid = ctx.wrap(_at(where, "path"), lambda: load_grid(full))
    map_id = _text(ctx, doc.get("id", Path(rel).stem), _at(where, "id"))
    ctx.grids[map_id] = grid
    family = _text(ctx, doc.get("family", "file"), _at(where, "family"))
    height, width = grid.shape
    return MapSpec(map_id=map_id, family=family, seed=0, height=int(height), width=int(width),
                   path=Path(rel).as_posix())


def _parse_maps(ctx: _Ctx, value: Any) -> tuple[MapSpec, ...]:
    """maps: size, families (name -> seeds) and/or files; map ids must be unique."""
    doc = _mapping(ctx, value, "maps", _MAPS_KEYS)
    if not doc.get("families") and not doc.get("files"):
        ctx.fail("maps", "list at least one of 'families' or 'files'")
    size = _parse_size(ctx, doc["size"], "maps.size") if "size" in doc else DEFAULT_SIZE
    maps: list[MapSpec] = []
    families = doc.get("families") or {}
    if not isinstance(families, dict):
        ctx.fail("maps.families", f"must be a mapping family: seeds, got {_show(families)}")
    for name, entry in families.items():
        maps += _family_maps(ctx, name, entry, _at("maps.families", str(name)), size)
    files = _items(ctx, doc["files"], "maps.files", scalar_ok=False) if doc.get("files") else []
    maps += [_file_map(ctx, f, _at("maps.files", i)) for i, f in enumerate(files)]
    ids = [m.map_id for m in maps]
    for m in maps:
        if ids.count(m.map_id) > 1:
            ctx.fail("maps", f"map id '{m.map_id}' appears twice")
    return tuple(maps)


def _parse_missions(ctx: _Ctx, value: Any, maps: tuple[MapSpec, ...]
                    ) -> MissionPlan | ScenarioPlan:
    """missions: patterns, n_targets, per_map (required), seed_base, clearance, min_separation;
    or scenarios (Moving AI `.scen` files), buckets, per_bucket."""
    w = "missions"
    if isinstance(value, dict) and "scenarios" in value:
        return parse_scenarios(ctx, value, maps)
    doc = _mapping(ctx, value, w, _MISSION_KEYS, ("patterns", "n_targets", "per_map"))
    pats = _items(ctx, doc["patterns"], _at(w, "patterns"))
    for i, p in enumerate(pats):
        if p not in PATTERNS:
            ctx.fail(_at(_at(w, "patterns"), i),
                     f"unknown pattern {_show(p)} (choose from: {', '.join(PATTERNS)})")
    counts = _items(ctx, doc["n_targets"], _at(w, "n_targets"))
    counts = [_bounded(ctx, n, _at(_at(w, "n_targets"), i), "missions.n_targets[]")
              for i, n in enumerate(counts)]
    per_map = _bounded(ctx, doc["per_map"], _at(w, "per_map"), "missions.per_map")
    seed_base = _bounded(ctx, doc.get("seed_base", 0), _at(w, "seed_base"), "missions.seed_base")
    if seed_base + per_map - 1 > INT64_MAX:  # mission seeds are seed_base .. + per_map - 1
        ctx.fail(_at(w, "seed_base"), f"must be an integer in [0, {INT64_MAX - per_map + 1:,d}]"
                 f" (mission seeds seed_base + 0 .. {per_map - 1:,d} stay within "
                 f"{INT64_MAX:,d}), got {_show(seed_base)}")
    return MissionPlan(
        patterns=_unique(ctx, pats, _at(w, "patterns")),
        n_targets=_unique(ctx, counts, _at(w, "n_targets")),
        per_map=per_map,
        seed_base=seed_base,
        clearance=_bounded(ctx, doc.get("clearance", 1.5), _at(w, "clearance"),
                           "missions.clearance"),
        min_separation=_bounded(ctx, doc.get("min_separation", 6.0), _at(w, "min_separation"),
                                "missions.min_separation"),
    )


def _parse_sequence(ctx: _Ctx, value: Any) -> Sequence:
    """sequence: `mission` (default) or {kind: patrol, epochs: E}."""
    if value is None or value == SEQUENCE_MISSION:
        return Sequence()
    if value == SEQUENCE_PATROL:
        ctx.fail("sequence", "a patrol needs its epochs: {kind: patrol, epochs: E}")
    doc = _mapping(ctx, value, "sequence", _SEQUENCE_KEYS, ("kind",))
    kind = doc["kind"]
    if kind not in (SEQUENCE_MISSION, SEQUENCE_PATROL):
        ctx.fail("sequence.kind", f"must be '{SEQUENCE_MISSION}' or '{SEQUENCE_PATROL}', "
                                  f"got {_show(kind)}")
    epochs = _bounded(ctx, doc.get("epochs", 1), "sequence.epochs", "sequence.epochs")
    if kind == SEQUENCE_MISSION and epochs != 1:
        ctx.fail("sequence.epochs", "only a patrol repeats (a mission sequence has 1 epoch)")
    return Sequence(kind, epochs)


# ------------------------------------------------------------------------------ conditions


def _closure(ctx: _Ctx, value: Any, where: str) -> tuple[str | None, int | None]:
    """closure: {event: NAME, before_leg: L} (0-based: L = 4 closes before the 5th leg)."""
    if value is None:
        return None, None
    doc = _mapping(ctx, value, where, _CLOSURE_KEYS, _CLOSURE_KEYS)
    return (_text(ctx, doc["event"], _at(where, "event")),
            _bounded(ctx, doc["before_leg"], _at(where, "before_leg"),
                     "conditions[].closure.before_leg"))


def _condition_algorithms(ctx: _Ctx, doc: dict, where: str,
                          default_algs: tuple[AlgorithmEntry, ...] | None
                          ) -> tuple[AlgorithmEntry, ...]:
    """The condition's own list (or the top-level one), with its overrides merged and checked."""
    if "algorithms" in doc:
        own = _parse_entries(ctx, doc["algorithms"], _at(where, "algorithms"))
        algs = _with_overrides(ctx, own, doc.get("overrides"), _at(where, "overrides"))
        _check_entries(ctx, algs, _at(where, "algorithms"), doc.get("overrides"),
                       _at(where, "overrides"))
        return algs
    if default_algs is None:
        ctx.fail(_at(where, "algorithms"), "required: the file has no top-level 'algorithms'")
    algs = _with_overrides(ctx, default_algs, doc.get("overrides"), _at(where, "overrides"))
    _check_entries(ctx, algs, "algorithms", doc.get("overrides"), _at(where, "overrides"))
    return algs


def _ceiling(ctx: _Ctx, value: Any, where: str) -> int:
    """A node ceiling: a positive integer no larger than the largest map allowed
    (limits.map_cells)."""
    return _bounded(ctx, value, where, "conditions[].node_ceiling")


def _parse_limits(ctx: _Ctx, value: Any) -> Limits:
    """limits: {run_keys, map_cells, seeds, targets}, positive integers raising the budget."""
    if value is None:
        return LIMITS
    doc = _mapping(ctx, value, "limits", tuple(f.name for f in dataclasses.fields(Limits)))
    return dataclasses.replace(LIMITS, **{k: _bounded(ctx, v, _at("limits", k), f"limits.{k}")
                                          for k, v in doc.items()})


def _check_mission_count(ctx: _Ctx, maps: tuple[MapSpec, ...],
                         plan: MissionPlan | ScenarioPlan) -> None:
    """Missions drawn = maps x patterns x target counts x per_map (or the scenario lines
    selected), within limits.run_keys."""
    scen = isinstance(plan, ScenarioPlan)
    n = plan.n_missions if scen else (len(maps) * len(plan.patterns) * len(plan.n_targets)
                                      * plan.per_map)
    if n > ctx.limits.run_keys:
        ctx.fail("missions" if scen else "missions.per_map", f"{n:,d} missions is more than "
                 f"the limit of {ctx.limits.run_keys:,d} (raise limits.run_keys to allow it)")


def _parse_condition(ctx: _Ctx, value: Any, where: str, plan: MissionPlan | ScenarioPlan,
                     default_algs: tuple[AlgorithmEntry, ...] | None,
                     seeds: tuple[int, ...]) -> Condition:
    """One condition; filters must name a drawn pattern / target count."""
    doc = _mapping(ctx, value, where, _CONDITION_KEYS, ("label",))
    label = _text(ctx, doc["label"], _at(where, "label"))
    algs = _condition_algorithms(ctx, doc, where, default_algs)
    ceiling = doc.get("node_ceiling")
    n_targets, pattern = doc.get("n_targets"), doc.get("pattern")
    if n_targets is not None and (not is_int(n_targets) or n_targets not in plan.n_targets):
        ctx.fail(_at(where, "n_targets"), f"must be one of missions.n_targets "
                                          f"{list(plan.n_targets)}, got {_show(n_targets)}")
    if pattern is not None and pattern not in plan.patterns:
        ctx.fail(_at(where, "pattern"), f"must be one of missions.patterns "
                                        f"{list(plan.patterns)}, got {_show(pattern)}")
    closure, before = _closure(ctx, doc.get("closure"), _at(where, "closure"))
    return Condition(
        label=label, algorithms=algs,
        seeds=_seeds(ctx, doc["seeds"], _at(where, "seeds")) if "seeds" in doc else seeds,
        node_ceiling=(None if ceiling is None
                      else _ceiling(ctx, ceiling, _at(where, "node_ceiling"))),
        n_targets=n_targets, pattern=pattern, closure=closure, closure_before_leg=before,
        notes=str(doc.get("notes") or ""))


def _closure_events(ctx: _Ctx, spec: MapSpec, cache: dict[str, frozenset]) -> frozenset:
    """The closure event names of a map (generated once, or read from the file's sidecar)."""
    if spec.map_id not in cache:
        from mira.grid.map_files import load_closures

        if spec.path is not None:
            events = load_closures(ctx.path.parent / spec.path)
        else:
            events = generate_map(spec.family, spec.seed, spec.height, spec.width,
                                  **spec.params).closures
        cache[spec.map_id] = frozenset(events)
    return cache[spec.map_id]


def _check_condition(ctx: _Ctx, cond: Condition, where: str, maps: tuple[MapSpec, ...],
                     plan: MissionPlan | ScenarioPlan, sequence: Sequence,
                     cache: dict[str, frozenset]) -> None:
    """Cross-field checks: the closure exists on every map and leaves legs on both sides."""
    if cond.closure is None:
        return
    cwhere = _at(where, "closure")
    if sequence.kind == SEQUENCE_PATROL:
        ctx.fail(cwhere, "closures apply to mission sequences, not to a patrol")
    for spec in maps:
        events = ctx.wrap(cwhere, lambda spec=spec: _closure_events(ctx, spec, cache))
        if cond.closure not in events:
            ctx.fail(_at(cwhere, "event"), f"unknown closure {cond.closure!r} on map "
                     f"'{spec.map_id}' (closures: {', '.join(sorted(events)) or 'none'})")
    counts = [cond.n_targets] if cond.n_targets is not None else plan.n_targets
    if cond.closure_before_leg >= min(counts):
        ctx.fail(_at(cwhere, "before_leg"), f"must be below the target count {min(counts)} "
                 f"(legs are 0-based), got {cond.closure_before_leg}")


def _parse_conditions(ctx: _Ctx, doc: dict, plan: MissionPlan | ScenarioPlan,
                      maps: tuple[MapSpec, ...],
                      sequence: Sequence, seeds: tuple[int, ...]) -> tuple[Condition, ...]:
    """conditions: the levels of the varied factor; labels unique."""
    default_algs = (_parse_entries(ctx, doc["algorithms"], "algorithms")
                    if doc.get("algorithms") is not None else None)
    if default_algs is not None:
        _check_entries(ctx, default_algs, "algorithms")
    items = _items(ctx, doc["conditions"], "conditions", scalar_ok=False)
    conds = [_parse_condition(ctx, v, _at("conditions", i), plan, default_algs, seeds)
             for i, v in enumerate(items)]
    _unique(ctx, [c.label for c in conds], "conditions")
    cache: dict[str, frozenset] = {}
    for i, cond in enumerate(conds):
        _check_condition(ctx, cond, _at("conditions", i), maps, plan, sequence, cache)
    return tuple(conds)


def _parse(path: Path) -> Definition:
    """Read and validate one definition file."""
    ctx = _Ctx(path)
    doc = _mapping(ctx, _read_yaml(path), "", _TOP_KEYS, _TOP_REQUIRED)
    ctx.limits = _parse_limits(ctx, doc.get("limits"))
    maps = _parse_maps(ctx, doc["maps"])
    plan = _parse_missions(ctx, doc["missions"], maps)
    _check_mission_count(ctx, maps, plan)
    seeds = _seeds(ctx, doc["seeds"], "seeds")
    sequence = _parse_sequence(ctx, doc.get("sequence"))
    return Definition(
        name=path.stem, source=str(path), title=_text(ctx, doc["title"], "title"),
        factor=_text(ctx, doc["factor"], "factor"), protocol=_parse_protocol(ctx, doc["protocol"]),
        maps=maps, missions=plan, seeds=seeds, sequence=sequence,
        conditions=_parse_conditions(ctx, doc, plan, maps, sequence, seeds),
        notes=str(doc.get("notes") or ""),
        runtime=_text(ctx, doc["runtime"], "runtime") if "runtime" in doc else "",
        limits=ctx.limits,
        analysis=_text(ctx, doc["analysis"], "analysis") if "analysis" in doc else "")


# ------------------------------------------------------------------------------ public API


def experiment_path(name_or_path: str, experiments_dir: Path = DEFAULT_DIR) -> Path:
    """The definition file: `exp9` -> experiments/exp9.yaml; a path is taken as is."""
    text = str(name_or_path)
    looks_like_path = text.endswith((".yaml", ".yml")) or "/" in text or "\\" in text
    path = Path(text) if looks_like_path else Path(experiments_dir) / f"{text}.yaml"
    if not path.is_file():
        choices = ", ".join(sorted(p.stem for p in Path(experiments_dir).glob("*.yaml")))
        raise InputError(f"experiment '{text}' not found ({path} does not exist; "
                         f"choose from: {choices or 'none'})")
    return path


def load_definition(name_or_path: str, experiments_dir: Path = DEFAULT_DIR) -> Definition:
    """Parse and validate a definition (title, factor, conditions...) without expanding it."""
    return _parse(experiment_path(name_or_path, experiments_dir))
