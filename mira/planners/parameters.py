"""Planner parameters as declared data: name, type, default and allowed range, for every
parameter an override can set, and the one check of an override against them.

A planner's parameters are the fields of its parameter dataclass (MIRA-PRM's `cfg`, a tree or
field planner's `params`) or, for a dataclass planner, its own fields, nested dataclasses
giving dotted names ("priors.eps"). Each of those classes may declare `RANGES`, a ClassVar
mapping a field to `(low, high)` (either end None: open) or to a tuple of choices
(`Choices`); a field it does not list gets the range of its type: booleans False/True, counts
(int) [0, 2**31 - 1], numbers (float) finite in [0, 1e12]. A tuple field's range applies to
each of its items; a default of None (PRM*'s k) is allowed as well.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from numbers import Real
from typing import Any

from mira.errors import InputError

IDENTITY = ("name", "profile")
"""Dataclass planner fields that name the planner, not parameters."""
INT_RANGE = (0, 2**31 - 1)
FLOAT_RANGE = (0.0, 1e12)


@dataclass(frozen=True)
class Choices:
    """A parameter that takes one of a few values."""

    values: tuple


@dataclass(frozen=True)
class Param:
    """One declared parameter."""

    name: str
    kind: str
    """bool, int, float, str, or tuple[int] / tuple[float]."""
    default: Any
    low: float | None = None
    high: float | None = None
    choices: tuple | None = None
    optional: bool = False
    """None is a value too (e.g. PRM*'s k: derived from the roadmap size)."""

    def range_text(self) -> str:
        """The allowed values, as a message or a table shows them."""
        if self.kind == "bool":
            text = "true or false"
        elif self.choices is not None:
            text = "one of " + ", ".join(repr(c) for c in self.choices)
        else:
            lo = "-inf" if self.low is None else _show(self.low)
            hi = "inf" if self.high is None else _show(self.high)
            noun = {"int": "an integer", "tuple[int]": "integers"}.get(self.kind, "a number")
            if self.kind.startswith("tuple"):
                noun = f"a list of {len(self.default)} {noun if noun == 'integers' else 'numbers'}"
                text = f"{noun}, each in [{lo}, {hi}]"
            else:
                text = f"{noun} in [{lo}, {hi}]"
        return text + (" or null" if self.optional else "")


def _show(x: float) -> str:
    return f"{x:,d}" if isinstance(x, int) else f"{x:g}"


def parameter_holder(planner: Any) -> tuple[str | None, Any]:
    """(attribute, object) holding the parameters: ("cfg", MiraConfig), ("params", ...), or
    (None, the planner) for a dataclass planner; (None, None) when it has none."""
    for attr in ("cfg", "params"):
        obj = getattr(planner, attr, None)
        if obj is not None and dataclasses.is_dataclass(obj):
            return attr, obj
    return (None, planner) if dataclasses.is_dataclass(planner) else (None, None)


def _kind(value: Any) -> str:
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int):
        return "int"
    if isinstance(value, float):
        return "float"
    if isinstance(value, str):
        return "str"
    if isinstance(value, tuple):
        items = {_kind(v) for v in value}
        return "tuple[float]" if "float" in items else "tuple[int]"
    return type(value).__name__


def _param(name: str, value: Any, declared: Any) -> Param:
    """The parameter `name` with current `value` and its declared range (else its type's)."""
    if value is None:  # e.g. PRM*'s k: the range of the counts it may be set to
        low, high = declared or INT_RANGE
        return Param(name, "int", None, low, high, optional=True)
    kind = _kind(value)
    if isinstance(declared, Choices):
        return Param(name, kind, value, choices=declared.values)
    if kind == "bool":
        return Param(name, kind, value, choices=(False, True))
    if kind == "str":
        return Param(name, kind, value, choices=(value,))
    low, high = declared if declared is not None else (
        INT_RANGE if kind in ("int", "tuple[int]") else FLOAT_RANGE)
    return Param(name, kind, value, low, high)


def _walk(obj: Any, prefix: str, skip: tuple[str, ...]) -> list[Param]:
    ranges = getattr(type(obj), "RANGES", {})
    out: list[Param] = []
    for f in dataclasses.fields(obj):
        if f.name in skip:
            continue
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            out.extend(_walk(value, f"{prefix}{f.name}.", ()))
            continue
        out.append(_param(prefix + f.name, value, ranges.get(f.name)))
    return out


def declared_parameters(planner: Any) -> dict[str, Param]:
    """Every parameter of a planner instance, by (dotted) name, with its current value."""
    holder, obj = parameter_holder(planner)
    if obj is None:
        return {}
    return {p.name: p for p in _walk(obj, "", IDENTITY if holder is None else ())}


def _fail(where: str, param: Param, value: Any) -> None:
    prefix = f"{where}: " if where else ""
    raise InputError(f"{prefix}must be {param.range_text()}, got {value!r}")


def check_value(param: Param, value: Any, where: str) -> Any:
    """The override value as the parameter's type; InputError naming the range otherwise."""
    if value is None:
        if param.optional:
            return None
        _fail(where, param, value)
    if param.choices is not None:  # a bool takes only True/False, never 0/1
        if isinstance(value, bool) != (param.kind == "bool") or value not in param.choices:
            _fail(where, param, value)
        return value
    if param.kind.startswith("tuple"):
        if not isinstance(value, list | tuple) or len(value) != len(param.default):
            _fail(where, param, value)
        item = Param(param.name, param.kind[6:-1], 0, param.low, param.high)
        try:
            return tuple(check_value(item, v, "") for v in value)
        except InputError:
            _fail(where, param, value)
    ok = isinstance(value, Real) and not isinstance(value, bool) and math.isfinite(value)
    if ok and param.kind == "int":
        ok = float(value).is_integer()
    if ok:
        ok = ((param.low is None or value >= param.low)
              and (param.high is None or value <= param.high))
    if not ok:
        _fail(where, param, value)
    return int(value) if param.kind == "int" else float(value)


def checked_overrides(planner: Any, overrides: dict, algorithm: str) -> dict[str, Any]:
    """The values overrides set on a planner of `algorithm`, each checked against its declared
    parameter (the parameters read once); InputError naming the valid keys for an unknown one."""
    params = declared_parameters(planner)
    out = {}
    for key, value in sorted(overrides.items()):
        where = f"algorithm '{algorithm}' override '{key}'"
        if key not in params:
            names = ", ".join(params) or "none"
            raise InputError(f"{where}: unknown parameter '{key}' (its parameters: {names})")
        out[key] = check_value(params[key], value, where)
    return out
