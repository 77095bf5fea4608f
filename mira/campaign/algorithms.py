"""The algorithms of an experiment definition: entries, parameter overrides and their checks.

An entry is `name` or `{name, profile, overrides}`; a plug-in entry adds `entry: "pkg.mod:Class"`
(importable from the definition's folder too) or `command: [program, args...]` (run in the
definition's folder; `honours_ceiling: true` when a node ceiling binds it). A condition's
per-algorithm overrides merge into the entries it runs. Each distinct configuration is built
once while the file loads, so an unknown parameter or a value of the wrong kind fails naming
its field; the parameters and their ranges are the planners' declared data
(`mira.planners.parameters`).
"""

from __future__ import annotations

import dataclasses
import math
import shlex
from dataclasses import dataclass, field
from typing import Any

from mira.campaign.field_checks import _at, _Ctx, _items, _mapping, _show, _unique
from mira.campaign.spec import canonical_overrides
from mira.planners.parameters import check_value, declared_parameters
from mira.planners.registry import (
    PlannerSpec,
    get_spec,
    make_planner,
    register_plugin,
)

_ALGORITHM_KEYS = ("name", "profile", "overrides", "entry", "command", "honours_ceiling")


@dataclass(frozen=True)
class AlgorithmEntry:
    """One planner configuration: algorithm name, profile and parameter overrides."""

    name: str
    profile: str
    overrides: dict = field(default_factory=dict)
    plugin: str = ""
    """A plug-in's identity token (RunSpec.plugin); empty for a built-in planner."""

    @property
    def overrides_json(self) -> str:
        """The overrides as canonical JSON (what a RunSpec carries)."""
        return canonical_overrides(self.overrides)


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


def _command_argv(ctx: _Ctx, value: Any, where: str) -> list[str]:
    """A command: a non-empty list of strings (or one string, split like a shell would)."""
    if isinstance(value, str):
        value = shlex.split(value)
    if not isinstance(value, list) or not value or not all(
            isinstance(v, str) and v for v in value):
        ctx.fail(where, f"must be a program and its arguments, e.g. [\"./my_planner\", "
                        f"\"--flag\"], got {_show(value)}")
    return value


def _register_plugin(ctx: _Ctx, doc: dict, where: str) -> PlannerSpec:
    """Load the plug-in an entry names (`entry` or `command`) under its `name`."""
    if "entry" in doc and "command" in doc:
        ctx.fail(where, "give either entry (module:Class) or command, not both")
    if "honours_ceiling" in doc and "command" not in doc:
        ctx.fail(_at(where, "honours_ceiling"), "only for a command (a plug-in class declares "
                                                "it as a class attribute)")
    name = doc["name"]
    if "entry" in doc:
        if not isinstance(doc["entry"], str):
            ctx.fail(_at(where, "entry"), f"must be module:Class, got {_show(doc['entry'])}")
        spec = ctx.wrap(_at(where, "entry"), lambda: register_plugin(
            name, entry=doc["entry"], base_dir=ctx.path.parent))
    else:
        argv = _command_argv(ctx, doc["command"], _at(where, "command"))
        flag = doc.get("honours_ceiling", False)
        if not isinstance(flag, bool):
            ctx.fail(_at(where, "honours_ceiling"), f"must be true or false, got {_show(flag)}")
        spec = ctx.wrap(_at(where, "command"), lambda: register_plugin(
            name, command=argv, honours_ceiling=flag, base_dir=ctx.path.parent))
    if ctx.plugins.setdefault(name, spec.plugin.token) != spec.plugin.token:
        ctx.fail(where, f"plug-in name '{name}' names another plug-in earlier in this file")
    return spec


def _parse_entry(ctx: _Ctx, value: Any, where: str) -> AlgorithmEntry:
    """`name` or `{name, profile, overrides}` (a plug-in: plus `entry` or `command`); the name
    and profile must be registered."""
    doc = _mapping(ctx, value, where, _ALGORITHM_KEYS, ("name",)) if isinstance(value, dict) \
        else {"name": value}
    name_where = _at(where, "name") if isinstance(value, dict) else where
    if not isinstance(doc["name"], str):
        ctx.fail(name_where, f"must be an algorithm name, got {_show(doc['name'])}")
    if "entry" in doc or "command" in doc:
        spec = _register_plugin(ctx, doc, where)
    elif "honours_ceiling" in doc:
        ctx.fail(_at(where, "honours_ceiling"), "only for a command")
    else:
        spec = ctx.wrap(name_where, lambda: get_spec(doc["name"]))
    profile = doc.get("profile", spec.profile)
    if profile not in spec.profiles:
        ctx.fail(_at(where, "profile"), f"unknown profile {_show(profile)} for algorithm "
                                        f"'{spec.name}' (choose from: {', '.join(spec.profiles)})")
    return AlgorithmEntry(spec.name, profile, _overrides(ctx, doc.get("overrides"),
                                                         _at(where, "overrides")),
                          spec.plugin.token if spec.plugin is not None else "")


def _parse_entries(ctx: _Ctx, value: Any, where: str) -> tuple[AlgorithmEntry, ...]:
    """A non-empty list of algorithm entries, no configuration listed twice."""
    items = _items(ctx, value, where, scalar_ok=False)
    entries = [_parse_entry(ctx, v, _at(where, i)) for i, v in enumerate(items)]
    keys = [(e.name, e.profile, e.overrides_json) for e in entries]
    _unique(ctx, keys, where)
    return tuple(entries)


def _check_entry(ctx: _Ctx, entry: AlgorithmEntry, where: str) -> None:
    """Check each override against the planner's declared parameters (name, type, range),
    then build the planner once per distinct configuration, so bad overrides fail at load."""
    key = (entry.name, entry.profile, entry.overrides_json)
    if key in ctx.checked:
        return
    dkey = (entry.name, entry.profile)
    if dkey not in ctx.defaults:
        ctx.defaults[dkey] = ctx.wrap(where, lambda: make_planner(entry.name, entry.profile))
    params = declared_parameters(ctx.defaults[dkey])
    for param, value in entry.overrides.items():
        if param not in params:
            ctx.fail(_at(where, param), f"unknown parameter '{param}' of '{entry.name}' (its "
                                        f"parameters: {', '.join(params) or 'none'})")
        ctx.wrap(_at(where, param), lambda p=params[param], v=value: check_value(p, v, ""))
    ctx.wrap(where, lambda: make_planner(entry.name, entry.profile, entry.overrides))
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


def _check_entries(ctx: _Ctx, entries: tuple[AlgorithmEntry, ...], where: str,
                   cond_overrides: Any = None, cond_where: str = "") -> None:
    """Check each entry; errors point at the condition's overrides or the entry itself."""
    for i, entry in enumerate(entries):
        if isinstance(cond_overrides, dict) and entry.name in cond_overrides:
            _check_entry(ctx, entry, _at(cond_where, entry.name))
        else:
            _check_entry(ctx, entry, _at(_at(where, i), "overrides"))
