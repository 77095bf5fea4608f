"""Field checks and YAML reading for experiment definitions (`mira.campaign.definition`).

Every check takes the file's error context `_Ctx`, so a failure is an `InputError` naming the
file and the field path (`experiments/exp3.yaml: conditions[2].node_ceiling: ...`); a numeric
field is checked against its range declared in `mira.campaign.bounds` (`_bounded`), and the
message names that range. The YAML reader rejects duplicate keys and reports the line and column
of a malformed document.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, NoReturn

import yaml

from mira.campaign.bounds import INT64_MAX, Bound, bound
from mira.campaign.spec import LIMITS
from mira.errors import InputError
from mira.util.numbers import is_int

# ---------------------------------------------------------------------------- field checks


class _Ctx:
    """Error context of one file: every failure names the file and the field path."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.file = str(path)
        self.checked: set[tuple[str, str, str]] = set()
        self.defaults: dict[tuple[str, str], Any] = {}
        self.plugins: dict[str, str] = {}
        """Plug-ins this file loaded: name -> identity token."""
        self.limits = LIMITS  # the definition's `limits:` replace it once parsed
        self.grids: dict[str, Any] = {}
        """Grids of the `files:` maps read while parsing, by map id (scenario checks)."""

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


INT_MAX = INT64_MAX
"""The largest integer a definition may hold: records and manifests store integers as int64."""


def _bounded(ctx: _Ctx, value: Any, where: str, name: str) -> Any:
    """A value within the declared bound `name` (`mira.campaign.bounds.BOUNDS`), under the
    file's size budget; the message names the range (and the budget field that caps it)."""
    b = bound(name)
    if not b.accepts(value, ctx.limits):
        capped = b.limit is not None and b.high_for(ctx.limits) < b.high
        budget = f" (limits.{b.limit}; raise it under `limits:` to allow more)" if capped else ""
        ctx.fail(where, f"must be {b.describe(ctx.limits)}{budget}, got {_show(value)}")
    return int(value) if b.kind is int else float(value)


def _int(ctx: _Ctx, value: Any, where: str, minimum: int = 1, maximum: int = INT_MAX) -> int:
    """An integer in [minimum, maximum] (booleans are not integers)."""
    b = Bound(int, minimum, maximum)
    if not b.accepts(value):
        ctx.fail(where, f"must be {b.describe()}, got {_show(value)}")
    return int(value)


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
    """Planner seeds: a count n (seeds 0..n-1) or an explicit list of seeds (bounds `seeds`,
    `seeds[]`)."""
    if is_int(value):
        return tuple(range(_bounded(ctx, value, where, "seeds")))
    if not isinstance(value, list) or not value:
        ctx.fail(where, f"must be a count of seeds, {bound('seeds').describe(ctx.limits)}, or "
                        f"a non-empty list of seeds, each {bound('seeds[]').describe()}, got "
                        f"{_show(value)}")
    items = _items(ctx, value, where, scalar_ok=False)
    if len(items) > ctx.limits.seeds:
        ctx.fail(where, f"{len(items):,d} seeds is more than the limit of "
                        f"{ctx.limits.seeds:,d} (raise limits.seeds to allow it)")
    return _unique(ctx, [_bounded(ctx, s, _at(where, i), "seeds[]")
                         for i, s in enumerate(items)], where)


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
