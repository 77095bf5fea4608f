"""The single registry of map families and `generate_map`, the one way to build a seeded map.

`generate_map(family, seed, height, width, **params)` coerces parameters (they may arrive as
strings from the CLI), validates them, seeds the family's RNG from (seed, a stable per-family
id), builds the layout and keeps the largest 4-connected free component. The same arguments
always give a byte-identical grid.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import textwrap
import typing
import zlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import ndimage

from mira.errors import InputError
from mira.grid import generators as gen
from mira.grid import layouts as lay
from mira.grid.occupancy import OccupancyGrid

#: keep_out grows the closure cells by this many cells (Chebyshev, i.e. a 5x5 square).
KEEP_OUT_GROW = 2
_TRUE = {"true", "1", "yes", "on"}
_FALSE = {"false", "0", "no", "off"}


@dataclass(frozen=True)
class GeneratedMap:
    """A generated map with everything a manifest needs to rebuild and describe it."""

    grid: OccupancyGrid
    family: str
    seed: int
    params: dict[str, object]
    closures: dict[str, np.ndarray]
    keep_out: np.ndarray


@dataclass(frozen=True)
class Family:
    """A registered map family: name, one-line description, parameter type and builder."""

    name: str
    description: str
    params_type: type
    build: Callable[[Any, np.random.Generator, int, int], gen.Built]


_FAMILY_LIST = [
    Family("maze", "Recursive-backtracker maze on 16x16 macro cells, 6-wide corridors.",
           gen.MazeParams, gen.build_maze),
    Family("rooms", "3x4 walled rooms, 1-2 doors of width 4-6 per shared wall, furniture.",
           gen.RoomsParams, gen.build_rooms),
    Family("random", "Random axis-aligned rectangles (sides 3-12) until 20% is occupied.",
           gen.RandomParams, gen.build_random),
    Family("regular", "BESS plant: 4x6 container blocks of 10x14, 4-cell aisles, 6-cell road.",
           lay.RegularParams, lay.build_regular),
    Family("cross-zone", "Two container zones split by a wall with 3 crossings of width 5.",
           lay.CrossZoneParams, lay.build_cross_zone),
    Family("bottleneck", "Two container halves split by a 2-thick wall with one 10-cell gap.",
           lay.BottleneckParams, lay.build_bottleneck),
    Family("gate-closure", "Two zones joined by gate-upper, pcs-aisle, gate-lower (closable).",
           lay.GateClosureParams, lay.build_gate_closure),
]

FAMILIES: dict[str, Family] = {f.name: f for f in _FAMILY_LIST}


def family_names() -> list[str]:
    """Registered family names, in registry order."""
    return list(FAMILIES)


def get_family(name: str) -> Family:
    """Look up a family; InputError listing the choices when unknown."""
    try:
        return FAMILIES[name]
    except (KeyError, TypeError):
        raise InputError(
            f"unknown map family {name!r} (choose from: {', '.join(family_names())})"
        ) from None


def param_docs(params_type: type) -> dict[str, str]:
    """Field name -> the docstring under it in the dataclass source ('' when unavailable)."""
    docs = {f.name: "" for f in dataclasses.fields(params_type)}
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(params_type)))
    except (OSError, TypeError, SyntaxError):
        return docs
    body = tree.body[0].body if tree.body and isinstance(tree.body[0], ast.ClassDef) else []
    for stmt, nxt in zip(body, body[1:], strict=False):
        if (isinstance(stmt, ast.AnnAssign) and isinstance(stmt.target, ast.Name)
                and stmt.target.id in docs and isinstance(nxt, ast.Expr)
                and isinstance(nxt.value, ast.Constant) and isinstance(nxt.value.value, str)):
            docs[stmt.target.id] = " ".join(nxt.value.value.split())
    return docs


def family_help(name: str) -> str:
    """Multi-line help for one family: description, then `param=default  doc` per parameter."""
    fam = get_family(name)
    defaults = dataclasses.asdict(fam.params_type())
    lines = [f"{fam.name}: {fam.description}"]
    for field_name, doc in param_docs(fam.params_type).items():
        lines.append(f"  {field_name}={defaults[field_name]}  {doc}")
    return "\n".join(lines)


def _coerce(value: object, typ: type, what: str) -> object:
    """Convert a user value (maybe a CLI string) to int, float or bool; InputError if not."""
    if typ is bool:
        if isinstance(value, bool | np.bool_):
            return bool(value)
        if isinstance(value, str) and value.strip().lower() in _TRUE | _FALSE:
            return value.strip().lower() in _TRUE
        raise InputError(f"{what} must be a boolean (true/false), got {value!r}")
    if isinstance(value, bool | np.bool_):
        raise InputError(f"{what} must be a{'n integer' if typ is int else ' number'}, "
                         f"got {value!r}")
    try:
        if typ is int:
            if isinstance(value, float | np.floating) and float(value).is_integer():
                return int(value)
            if isinstance(value, int | np.integer):
                return int(value)
            if isinstance(value, str):
                return int(value.strip())
            raise ValueError
        if isinstance(value, int | float | np.number | str):
            return float(value)
        raise ValueError
    except (ValueError, OverflowError):
        kind = "an integer" if typ is int else "a number"
        raise InputError(f"{what} must be {kind}, got {value!r}") from None


def make_params(family: str, **params: object) -> Any:
    """The family's parameter dataclass with overrides coerced; InputError for bad names/values."""
    fam = get_family(family)
    hints = typing.get_type_hints(fam.params_type)
    names = [f.name for f in dataclasses.fields(fam.params_type)]
    values = {}
    for key, value in params.items():
        if key not in names:
            raise InputError(f"unknown parameter {key!r} for family '{family}' "
                             f"(parameters: {', '.join(names)})")
        values[key] = _coerce(value, hints[key], f"parameter '{key}' for family '{family}'")
    return fam.params_type(**values)


def family_rng(family: str, seed: int) -> np.random.Generator:
    """The generator a family draws from: SeedSequence([seed, crc32(family)])."""
    return np.random.default_rng(np.random.SeedSequence([seed, zlib.crc32(family.encode())]))


def closure_keep_out(closures: Mapping[str, np.ndarray], shape: tuple[int, int]) -> np.ndarray:
    """Union of the closure cells grown by KEEP_OUT_GROW cells (all False without closures)."""
    mask = np.zeros(shape, dtype=bool)
    for cells in closures.values():
        mask[cells[:, 0], cells[:, 1]] = True
    if mask.any():
        size = 2 * KEEP_OUT_GROW + 1
        mask = ndimage.binary_dilation(mask, structure=np.ones((size, size), dtype=bool))
    return mask


def _readonly(arr: np.ndarray) -> np.ndarray:
    """A contiguous read-only copy, so a frozen GeneratedMap cannot be changed in place."""
    out = np.array(arr, copy=True)
    out.setflags(write=False)
    return out


def generate_map(family: str, seed: int, height: int = 96, width: int = 128,
                 **params: object) -> GeneratedMap:
    """Build the seeded map of a family; deterministic in (family, seed, size, params)."""
    fam = get_family(family)
    p = make_params(family, **params)
    seed = int(_coerce(seed, int, "seed"))
    if seed < 0:
        raise InputError(f"seed must be a non-negative integer, got {seed}")
    height = int(_coerce(height, int, "map height"))
    width = int(_coerce(width, int, "map width"))
    if height < 1 or width < 1:
        raise InputError(f"map size must be positive, got {height}x{width}")
    p.validate(height, width)
    built = fam.build(p, family_rng(family, seed), height, width)
    free = OccupancyGrid(built.free).largest_component_mask()
    if not free.any():
        raise InputError(f"family '{family}' with these parameters left no free cells")
    values = dataclasses.asdict(p)
    name = f"{family}-s{seed}"
    grid = OccupancyGrid(free, None, name, {"family": family, "seed": seed, "params": values})
    closures = {k: _readonly(v) for k, v in built.closures.items()}
    return GeneratedMap(grid, family, seed, dict(values), closures,
                        _readonly(closure_keep_out(closures, grid.shape)))
