"""Experiment definitions (`experiments/*.yaml`): parse, validate and expand into a `Design`.

A definition names the maps, the missions drawn on them, the planner seeds, the algorithms
(with profile and parameter overrides) and the varied factor as a list of labelled conditions.
`load_design` turns it into the maps, missions and one `RunSpec` per run key, in a stable order:
conditions, then maps, missions, algorithm entries and seeds, each in the order the file lists
them. The schema is documented in `experiments/README.md`. Every problem is an `InputError`
naming the file and the field path (`experiments/exp3.yaml: conditions[2].node_ceiling: ...`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from numbers import Integral, Real
from pathlib import Path
from typing import Any, NoReturn

import yaml

from mira.campaign.spec import (
    SEQUENCE_MISSION,
    SEQUENCE_PATROL,
    Design,
    MapSpec,
    MissionSpec,
    Protocol,
    RunSpec,
    canonical_overrides,
)
from mira.errors import InputError
from mira.grid.families import generate_map, get_family, make_params
from mira.grid.missions import PATTERNS
from mira.planners.registry import get_spec, make_planner

DEFAULT_DIR = Path("experiments")
DEFAULT_SIZE = (96, 128)

_TOP_KEYS = ("title", "factor", "notes", "runtime", "analysis", "protocol", "maps", "missions",
             "seeds", "algorithms", "sequence", "conditions")
_TOP_REQUIRED = ("title", "factor", "protocol", "maps", "missions", "seeds", "conditions")
_PROTOCOL_KEYS = ("deadline_s", "par_factor", "seeds_per_unit", "resamples")
_MAPS_KEYS = ("size", "families", "files")
_FAMILY_KEYS = ("seeds", "params")
_FILE_KEYS = ("path", "id", "family")
_MISSION_KEYS = ("patterns", "n_targets", "per_map", "seed_base", "clearance",
                 "min_separation")
_ALGORITHM_KEYS = ("name", "profile", "overrides")
_SEQUENCE_KEYS = ("kind", "epochs")
_CONDITION_KEYS = ("label", "notes", "node_ceiling", "n_targets", "pattern", "closure",
                   "algorithms", "overrides", "seeds")
_CLOSURE_KEYS = ("event", "before_leg")


# ------------------------------------------------------------------------ parsed definition


@dataclass(frozen=True)
class AlgorithmEntry:
    """One planner configuration: algorithm name, profile and parameter overrides."""

    name: str
    profile: str
    overrides: dict = field(default_factory=dict)

    @property
    def overrides_json(self) -> str:
        """The overrides as canonical JSON (what a RunSpec carries)."""
        return canonical_overrides(self.overrides)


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
    missions: MissionPlan
    seeds: tuple[int, ...]
    sequence: Sequence
    conditions: tuple[Condition, ...]
    notes: str = ""
    runtime: str = ""
    """How long `mira run` took, as measured (free text, shown by `mira list`)."""
    analysis: str = ""
    """Which paper analysis `mira analyze` applies (e.g. exp9 for a frozen-holdout-style
    study on one's own maps); empty: the one named like the file."""


# ---------------------------------------------------------------------------- field checks


class _Ctx:
    """Error context of one file: every failure names the file and the field path."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.file = str(path)
        self.checked: set[tuple[str, str, str]] = set()
        self.defaults: dict[tuple[str, str], Any] = {}

    def fail(self, where: str, msg: str) -> NoReturn:
        """Raise the InputError for field `where`."""
        prefix = f"{self.file}: {where}: " if where else f"{self.file}: "
        raise InputError(prefix + msg)

    def wrap(self, where: str, fn: Callable[[], Any]) -> Any:
        """Call fn, re-raising its InputError (or ValueError/TypeError) under this field."""
        try:
            return fn()
        except (InputError, ValueError, TypeError) as exc:
            self.fail(where, str(exc))


def _at(where: str, key: str | int) -> str:
    """Field path of a child: `a.b` for keys, `a[2]` for list items."""
    if isinstance(key, int):
        return f"{where}[{key}]"
    return f"{where}.{key}" if where else key


def _mapping(ctx: _Ctx, value: Any, where: str, allowed: Iterable[str],
             required: Iterable[str] = ()) -> dict:
    """A mapping with only `allowed` keys and every `required` one."""
    allowed = tuple(allowed)
    if not isinstance(value, dict):
        ctx.fail(where, f"must be a mapping with keys {', '.join(allowed)}, got {_show(value)}")
    for key in value:
        if key not in allowed:
            ctx.fail(_at(where, str(key)), f"unknown key (allowed: {', '.join(allowed)})")
    for key in required:
        if key not in value:
            ctx.fail(_at(where, key), "required key is missing")
    return value


def _show(value: Any) -> str:
    """A short rendering of a bad value for messages."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _is_int(value: Any) -> bool:
    return isinstance(value, Integral) and not isinstance(value, bool)


def _int(ctx: _Ctx, value: Any, where: str, minimum: int = 1) -> int:
    """An integer >= minimum (booleans are not integers)."""
    if not _is_int(value) or value < minimum:
        kind = "a positive integer" if minimum == 1 else f"an integer >= {minimum}"
        ctx.fail(where, f"must be {kind}, got {_show(value)}")
    return int(value)


def _number(ctx: _Ctx, value: Any, where: str, minimum: float | None = None,
            positive: bool = False) -> float:
    """A finite number (optionally > 0 or >= minimum)."""
    ok = isinstance(value, Real) and not isinstance(value, bool) and math.isfinite(value)
    if ok and positive:
        ok = value > 0
    if ok and minimum is not None:
        ok = value >= minimum
    if not ok:
        kind = ("a positive number" if positive else
                f"a number >= {minimum}" if minimum is not None else "a finite number")
        ctx.fail(where, f"must be {kind}, got {_show(value)}")
    return float(value)


def _text(ctx: _Ctx, value: Any, where: str) -> str:
    """A non-empty string."""
    if not isinstance(value, str) or not value.strip():
        ctx.fail(where, f"must be a non-empty string, got {_show(value)}")
    return value.strip()


def _items(ctx: _Ctx, value: Any, where: str, scalar_ok: bool = True) -> list:
    """A non-empty list (a single scalar counts as a one-item list when scalar_ok)."""
    if scalar_ok and not isinstance(value, list | dict):
        value = [value]
    if not isinstance(value, list) or not value:
        ctx.fail(where, f"must be a non-empty list, got {_show(value)}")
    return value


def _unique(ctx: _Ctx, values: list, where: str) -> tuple:
    """The values as a tuple; InputError naming the first repeated one."""
    seen: set = set()
    for i, v in enumerate(values):
        if v in seen:
            ctx.fail(_at(where, i), f"{_show(v)} is listed twice")
        seen.add(v)
    return tuple(values)


def _seeds(ctx: _Ctx, value: Any, where: str) -> tuple[int, ...]:
    """Planner seeds: a count n (seeds 0..n-1) or an explicit list of non-negative integers."""
    if _is_int(value):
        return tuple(range(_int(ctx, value, where)))
    items = _items(ctx, value, where, scalar_ok=False)
    return _unique(ctx, [_int(ctx, s, _at(where, i), 0) for i, s in enumerate(items)], where)


# ------------------------------------------------------------------------------ YAML reading


class _Loader(yaml.SafeLoader):
    """SafeLoader that rejects duplicate keys in a mapping (PyYAML keeps the last silently)."""


def _construct_mapping(loader: _Loader, node: yaml.MappingNode, deep: bool = False) -> dict:
    """Build a mapping, raising a marked error at the second occurrence of a key."""
    loader.flatten_mapping(node)
    seen: list = []
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {key!r}", key_node.start_mark)
        seen.append(key)
    return loader.construct_mapping(node, deep)


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def _read_yaml(path: Path) -> Any:
    """The YAML document of `path`; InputError naming the file (and line when malformed)."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read experiment file: {exc}") from exc
    try:
        return yaml.load(text, Loader=_Loader)  # a SafeLoader subclass
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        problem = exc.problem or exc.context or "cannot parse"
        raise InputError(f"{path}: {where}malformed YAML: {problem}") from None
    except yaml.YAMLError as exc:
        raise InputError(f"{path}: malformed YAML: {exc}") from None


# ------------------------------------------------------------------------- section parsers


def _parse_protocol(ctx: _Ctx, value: Any) -> Protocol:
    """protocol: deadline_s, par_factor (required), seeds_per_unit, resamples (optional)."""
    doc = _mapping(ctx, value, "protocol", _PROTOCOL_KEYS, ("deadline_s", "par_factor"))
    spu = doc.get("seeds_per_unit")
    return Protocol(
        deadline_s=_number(ctx, doc["deadline_s"], "protocol.deadline_s", positive=True),
        par_factor=_number(ctx, doc["par_factor"], "protocol.par_factor", minimum=1.0),
        seeds_per_unit=None if spu is None else _int(ctx, spu, "protocol.seeds_per_unit"),
        resamples=_int(ctx, doc.get("resamples", Protocol.resamples), "protocol.resamples"),
    )


def _parse_size(ctx: _Ctx, value: Any, where: str) -> tuple[int, int]:
    """[height, width], positive integers."""
    if not isinstance(value, list) or len(value) != 2:
        ctx.fail(where, f"must be [height, width], got {_show(value)}")
    return _int(ctx, value[0], _at(where, 0)), _int(ctx, value[1], _at(where, 1))


def _family_maps(ctx: _Ctx, name: Any, value: Any, where: str,
                 size: tuple[int, int]) -> list[MapSpec]:
    """`family: [seeds]` or `family: {seeds: [...], params: {...}}` -> one MapSpec per seed."""
    ctx.wrap(where, lambda: get_family(name))
    doc = _mapping(ctx, value, where, _FAMILY_KEYS, ("seeds",)) if isinstance(value, dict) \
        else {"seeds": value}
    items = _items(ctx, doc["seeds"], _at(where, "seeds"))
    seeds = _unique(ctx, [_int(ctx, s, _at(_at(where, "seeds"), i), 0)
                          for i, s in enumerate(items)], _at(where, "seeds"))
    raw = doc.get("params") or {}
    pwhere = _at(where, "params")
    if not isinstance(raw, dict):
        ctx.fail(pwhere, f"must be a mapping of parameter: value, got {_show(raw)}")
    params = ctx.wrap(pwhere, lambda: make_params(name, **{str(k): v for k, v in raw.items()}))
    ctx.wrap(pwhere, lambda: params.validate(*size))
    values = {k: getattr(params, k) for k in raw}
    return [MapSpec(map_id=f"{name}-s{s}", family=name, seed=s, height=size[0], width=size[1],
                    params=dict(values)) for s in seeds]


def _file_map(ctx: _Ctx, value: Any, where: str) -> MapSpec:
    """`path` or `{path, id, family}`: a map file relative to the experiment file."""
    from mira.grid.io import load_grid

    doc = _mapping(ctx, value, where, _FILE_KEYS, ("path",)) if isinstance(value, dict) \
        else {"path": value}
    rel = _text(ctx, doc["path"], _at(where, "path"))
    full = ctx.path.parent / rel
    if not full.is_file():
        ctx.fail(_at(where, "path"), f"map file '{full}' does not exist")
    grid = ctx.wrap(_at(where, "path"), lambda: load_grid(full))
    map_id = _text(ctx, doc.get("id", Path(rel).stem), _at(where, "id"))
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


def _parse_missions(ctx: _Ctx, value: Any) -> MissionPlan:
    """missions: patterns, n_targets, per_map (required), seed_base, clearance, min_separation."""
    w = "missions"
    doc = _mapping(ctx, value, w, _MISSION_KEYS, ("patterns", "n_targets", "per_map"))
    pats = _items(ctx, doc["patterns"], _at(w, "patterns"))
    for i, p in enumerate(pats):
        if p not in PATTERNS:
            ctx.fail(_at(_at(w, "patterns"), i),
                     f"unknown pattern {_show(p)} (choose from: {', '.join(PATTERNS)})")
    counts = _items(ctx, doc["n_targets"], _at(w, "n_targets"))
    counts = [_int(ctx, n, _at(_at(w, "n_targets"), i)) for i, n in enumerate(counts)]
    return MissionPlan(
        patterns=_unique(ctx, pats, _at(w, "patterns")),
        n_targets=_unique(ctx, counts, _at(w, "n_targets")),
        per_map=_int(ctx, doc["per_map"], _at(w, "per_map")),
        seed_base=_int(ctx, doc.get("seed_base", 0), _at(w, "seed_base"), 0),
        clearance=_number(ctx, doc.get("clearance", 1.5), _at(w, "clearance")),
        min_separation=_number(ctx, doc.get("min_separation", 6.0), _at(w, "min_separation"),
                               minimum=0.0),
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
    epochs = _int(ctx, doc.get("epochs", 1), "sequence.epochs")
    if kind == SEQUENCE_MISSION and epochs != 1:
        ctx.fail("sequence.epochs", "only a patrol repeats (a mission sequence has 1 epoch)")
    return Sequence(kind, epochs)


# ------------------------------------------------------------------------------ algorithms


def _json_value(ctx: _Ctx, value: Any, where: str) -> Any:
    """An override value: a number, string, boolean, null or a list of them."""
    if isinstance(value, list):
        return [_json_value(ctx, v, _at(where, i)) for i, v in enumerate(value)]
    if value is None or isinstance(value, bool | str | int):
        return value
    if isinstance(value, float) and math.isfinite(value):
        return value
    ctx.fail(where, f"must be a number, string, boolean or list, got {_show(value)}")


def _overrides(ctx: _Ctx, value: Any, where: str) -> dict:
    """A mapping parameter -> value (dotted names reach nested configs: `priors.eps`)."""
    if value is None:
        return {}
    if not isinstance(value, dict):
        ctx.fail(where, f"must be a mapping of parameter: value, got {_show(value)}")
    for key in value:
        if not isinstance(key, str) or not key:
            ctx.fail(where, f"parameter names must be strings, got {_show(key)}")
    return {k: _json_value(ctx, v, _at(where, k)) for k, v in value.items()}


def _parse_entry(ctx: _Ctx, value: Any, where: str) -> AlgorithmEntry:
    """`name` or `{name, profile, overrides}`; the name and profile must be registered."""
    doc = _mapping(ctx, value, where, _ALGORITHM_KEYS, ("name",)) if isinstance(value, dict) \
        else {"name": value}
    name_where = _at(where, "name") if isinstance(value, dict) else where
    if not isinstance(doc["name"], str):
        ctx.fail(name_where, f"must be an algorithm name, got {_show(doc['name'])}")
    spec = ctx.wrap(name_where, lambda: get_spec(doc["name"]))
    profile = doc.get("profile", spec.profile)
    if profile not in spec.profiles:
        ctx.fail(_at(where, "profile"), f"unknown profile {_show(profile)} for algorithm "
                                        f"'{spec.name}' (choose from: {', '.join(spec.profiles)})")
    return AlgorithmEntry(spec.name, profile, _overrides(ctx, doc.get("overrides"),
                                                         _at(where, "overrides")))


def _parse_entries(ctx: _Ctx, value: Any, where: str) -> tuple[AlgorithmEntry, ...]:
    """A non-empty list of algorithm entries, no configuration listed twice."""
    items = _items(ctx, value, where, scalar_ok=False)
    entries = [_parse_entry(ctx, v, _at(where, i)) for i, v in enumerate(items)]
    keys = [(e.name, e.profile, e.overrides_json) for e in entries]
    _unique(ctx, keys, where)
    return tuple(entries)


def _resolve(obj: Any, path: list[str]) -> Any:
    """The default value a dotted override replaces (mirrors the registry's lookup)."""
    for attr in ("cfg", "params"):
        inner = getattr(obj, attr, None)
        if inner is not None and dataclasses.is_dataclass(inner):
            obj = inner
            break
    for name in path:
        obj = getattr(obj, name)
    return obj


def _type_error(default: Any, value: Any) -> str | None:
    """Why `value` cannot replace `default` (bool/int/float/str/tuple kinds), or None."""
    if default is None:
        return None
    if isinstance(default, bool):
        return None if isinstance(value, bool) else "must be true or false"
    if isinstance(default, int):
        return None if _is_int(value) else "must be an integer"
    if isinstance(default, float):
        return None if isinstance(value, int | float) and not isinstance(value, bool) \
            else "must be a number"
    if isinstance(default, str):
        return None if isinstance(value, str) else "must be a string"
    if isinstance(default, tuple):
        if not isinstance(value, list) or len(value) != len(default):
            return f"must be a list of {len(default)} values"
        errs = [_type_error(d, v) for d, v in zip(default, value, strict=True)]
        return next((f"item {i}: {e}" for i, e in enumerate(errs) if e), None)
    return None


def _check_entry(ctx: _Ctx, entry: AlgorithmEntry, where: str) -> None:
    """Build the planner once per distinct configuration, so bad overrides fail at load."""
    key = (entry.name, entry.profile, entry.overrides_json)
    if key in ctx.checked:
        return
    ctx.wrap(where, lambda: make_planner(entry.name, entry.profile, entry.overrides))
    dkey = (entry.name, entry.profile)
    if dkey not in ctx.defaults:
        ctx.defaults[dkey] = make_planner(entry.name, entry.profile)
    for param, value in entry.overrides.items():
        problem = _type_error(_resolve(ctx.defaults[dkey], param.split(".")), value)
        if problem:
            ctx.fail(_at(where, param), f"{problem}, got {_show(value)}")
    ctx.checked.add(key)


def _with_overrides(ctx: _Ctx, entries: tuple[AlgorithmEntry, ...], value: Any,
                    where: str) -> tuple[AlgorithmEntry, ...]:
    """Merge a condition's per-algorithm overrides (`{alg: {param: value}}`) into entries."""
    if value is None:
        return entries
    if not isinstance(value, dict):
        ctx.fail(where, f"must be a mapping algorithm: {{parameter: value}}, got {_show(value)}")
    names = {e.name for e in entries}
    extra: dict[str, dict] = {}
    for alg, params in value.items():
        if alg not in names:
            ctx.fail(_at(where, str(alg)), f"algorithm is not run in this condition "
                                          f"(run: {', '.join(sorted(names))})")
        extra[alg] = _overrides(ctx, params, _at(where, alg))
    return tuple(dataclasses.replace(e, overrides={**e.overrides, **extra[e.name]})
                 if e.name in extra else e for e in entries)


# ------------------------------------------------------------------------------ conditions


def _closure(ctx: _Ctx, value: Any, where: str) -> tuple[str | None, int | None]:
    """closure: {event: NAME, before_leg: L} (0-based: L = 4 closes before the 5th leg)."""
    if value is None:
        return None, None
    doc = _mapping(ctx, value, where, _CLOSURE_KEYS, _CLOSURE_KEYS)
    return (_text(ctx, doc["event"], _at(where, "event")),
            _int(ctx, doc["before_leg"], _at(where, "before_leg")))


def _check_entries(ctx: _Ctx, entries: tuple[AlgorithmEntry, ...], where: str,
                   cond_overrides: Any = None, cond_where: str = "") -> None:
    """Check each entry; errors point at the condition's overrides or the entry itself."""
    for i, entry in enumerate(entries):
        if isinstance(cond_overrides, dict) and entry.name in cond_overrides:
            _check_entry(ctx, entry, _at(cond_where, entry.name))
        else:
            _check_entry(ctx, entry, _at(_at(where, i), "overrides"))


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


def _parse_condition(ctx: _Ctx, value: Any, where: str, plan: MissionPlan,
                     default_algs: tuple[AlgorithmEntry, ...] | None,
                     seeds: tuple[int, ...]) -> Condition:
    """One condition; filters must name a drawn pattern / target count."""
    doc = _mapping(ctx, value, where, _CONDITION_KEYS, ("label",))
    label = _text(ctx, doc["label"], _at(where, "label"))
    algs = _condition_algorithms(ctx, doc, where, default_algs)
    ceiling = doc.get("node_ceiling")
    n_targets, pattern = doc.get("n_targets"), doc.get("pattern")
    if n_targets is not None and (not _is_int(n_targets) or n_targets not in plan.n_targets):
        ctx.fail(_at(where, "n_targets"), f"must be one of missions.n_targets "
                                          f"{list(plan.n_targets)}, got {_show(n_targets)}")
    if pattern is not None and pattern not in plan.patterns:
        ctx.fail(_at(where, "pattern"), f"must be one of missions.patterns "
                                        f"{list(plan.patterns)}, got {_show(pattern)}")
    closure, before = _closure(ctx, doc.get("closure"), _at(where, "closure"))
    return Condition(
        label=label, algorithms=algs,
        seeds=_seeds(ctx, doc["seeds"], _at(where, "seeds")) if "seeds" in doc else seeds,
        node_ceiling=None if ceiling is None else _int(ctx, ceiling, _at(where, "node_ceiling")),
        n_targets=n_targets, pattern=pattern, closure=closure, closure_before_leg=before,
        notes=str(doc.get("notes") or ""))


def _closure_events(ctx: _Ctx, spec: MapSpec, cache: dict[str, frozenset]) -> frozenset:
    """The closure event names of a map (generated once, or read from the file's sidecar)."""
    if spec.map_id not in cache:
        from mira.grid.io import load_closures

        if spec.path is not None:
            events = load_closures(ctx.path.parent / spec.path)
        else:
            events = generate_map(spec.family, spec.seed, spec.height, spec.width,
                                  **spec.params).closures
        cache[spec.map_id] = frozenset(events)
    return cache[spec.map_id]


def _check_condition(ctx: _Ctx, cond: Condition, where: str, maps: tuple[MapSpec, ...],
                     plan: MissionPlan, sequence: Sequence, cache: dict[str, frozenset]) -> None:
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


def _parse_conditions(ctx: _Ctx, doc: dict, plan: MissionPlan, maps: tuple[MapSpec, ...],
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
    maps = _parse_maps(ctx, doc["maps"])
    plan = _parse_missions(ctx, doc["missions"])
    seeds = _seeds(ctx, doc["seeds"], "seeds")
    sequence = _parse_sequence(ctx, doc.get("sequence"))
    return Definition(
        name=path.stem, source=str(path), title=_text(ctx, doc["title"], "title"),
        factor=_text(ctx, doc["factor"], "factor"), protocol=_parse_protocol(ctx, doc["protocol"]),
        maps=maps, missions=plan, seeds=seeds, sequence=sequence,
        conditions=_parse_conditions(ctx, doc, plan, maps, sequence, seeds),
        notes=str(doc.get("notes") or ""),
        runtime=_text(ctx, doc["runtime"], "runtime") if "runtime" in doc else "",
        analysis=_text(ctx, doc["analysis"], "analysis") if "analysis" in doc else "")


# ------------------------------------------------------------------------------- expansion


def _missions(defn: Definition) -> dict[str, list[MissionSpec]]:
    """Missions per map id: patterns x target counts x per_map, seeds seed_base + index."""
    plan = defn.missions
    out: dict[str, list[MissionSpec]] = {}
    for m in defn.maps:
        out[m.map_id] = [
            MissionSpec(mission_id=f"{m.map_id}-{pat}-{n}t-{i}", map_id=m.map_id, pattern=pat,
                        n_targets=n, seed=plan.seed_base + i, clearance=plan.clearance,
                        min_separation=plan.min_separation)
            for pat in plan.patterns for n in plan.n_targets for i in range(plan.per_map)]
    return out


def _records_per_run(defn: Definition, cond: Condition, mission: MissionSpec) -> int:
    """Planner-run records of one run key: 1; a patrol's queries; a closure run's stages."""
    if defn.sequence.kind == SEQUENCE_PATROL:
        return defn.sequence.epochs * (mission.n_targets + 1)
    if cond.closure is not None:
        return mission.n_targets
    return 1


def _condition_runs(defn: Definition, cond: Condition,
                    missions: list[MissionSpec]) -> tuple[list[RunSpec], int]:
    """The runs of one condition (maps, missions, algorithm entries, seeds) and their records."""
    runs: list[RunSpec] = []
    records = 0
    configs = [(e, cond.node_ceiling if get_spec(e.name).honours_ceiling else None,
                e.overrides_json) for e in cond.algorithms]
    for mis in missions:
        if (cond.n_targets is not None and mis.n_targets != cond.n_targets) or \
                (cond.pattern is not None and mis.pattern != cond.pattern):
            continue
        records += _records_per_run(defn, cond, mis) * len(configs) * len(cond.seeds)
        runs.extend(
            RunSpec(experiment=defn.name, condition=cond.label, map_id=mis.map_id,
                    mission_id=mis.mission_id, algorithm=e.name, profile=e.profile, seed=s,
                    node_ceiling=ceiling, overrides=ovr, sequence=defn.sequence.kind,
                    epochs=defn.sequence.epochs, closure=cond.closure,
                    closure_before_leg=cond.closure_before_leg)
            for e, ceiling, ovr in configs for s in cond.seeds)
    return runs, records


def _check_unique(defn: Definition, runs: list[RunSpec]) -> None:
    """Raise InputError when two runs share a run key."""
    seen: dict[str, RunSpec] = {}
    for run in runs:
        other = seen.setdefault(run.run_key, run)
        if other is not run:
            raise InputError(f"{defn.source}: run key {run.run_key} appears twice (condition "
                             f"'{run.condition}', mission '{run.mission_id}', algorithm "
                             f"'{run.algorithm}', seed {run.seed})")


def expand(defn: Definition) -> Design:
    """Expand a definition into its maps, missions and run keys (deterministic order)."""
    by_map = _missions(defn)
    all_missions = [mis for m in defn.maps for mis in by_map[m.map_id]]
    runs: list[RunSpec] = []
    records = 0
    for i, cond in enumerate(defn.conditions):
        cond_runs, cond_records = _condition_runs(defn, cond, all_missions)
        if not cond_runs:
            raise InputError(f"{defn.source}: conditions[{i}]: selects no mission")
        runs += cond_runs
        records += cond_records
    _check_unique(defn, runs)
    return Design(experiment=defn.name, protocol=defn.protocol, maps=defn.maps,
                  missions=tuple(all_missions), runs=tuple(runs), expected_records=records)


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


def load_design(name_or_path: str, experiments_dir: Path = DEFAULT_DIR) -> Design:
    """Parse, validate and expand a definition into its Design (maps, missions, run keys)."""
    return expand(load_definition(name_or_path, experiments_dir))


@dataclass(frozen=True)
class Listing:
    """One line of `mira list`."""

    name: str
    title: str
    run_keys: int
    records: int
    runtime: str


def list_experiments(experiments_dir: Path = DEFAULT_DIR) -> list[Listing]:
    """Every definition's name, title, run keys, expected records and measured run time."""
    out = []
    for path in sorted(Path(experiments_dir).glob("*.yaml"), key=lambda p: p.stem):
        defn = _parse(path)
        design = expand(defn)
        out.append(Listing(defn.name, defn.title, len(design.runs), design.expected_records,
                           defn.runtime))
    return out
