"""The family registry and `generate_map`: contract, coercion, errors, round-trips."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mira.errors import InputError
from mira.grid.families import (
    FAMILIES,
    GeneratedMap,
    family_help,
    family_rng,
    generate_map,
    make_params,
    param_docs,
)

NAMES = ["maze", "rooms", "random", "regular", "cross-zone", "bottleneck", "gate-closure"]


def test_registry_keys_and_descriptions() -> None:
    assert list(FAMILIES) == NAMES
    for name, fam in FAMILIES.items():
        assert fam.name == name
        assert fam.description and "\n" not in fam.description
        assert dataclasses.is_dataclass(fam.params_type)


@pytest.mark.parametrize("family", NAMES)
def test_every_parameter_is_documented(family: str) -> None:
    docs = param_docs(FAMILIES[family].params_type)
    assert docs and all(docs.values()), docs
    assert family in family_help(family)


@pytest.mark.parametrize("family", NAMES)
def test_generated_map_contract_and_params_round_trip(family: str) -> None:
    m = generate_map(family, 5)
    assert isinstance(m, GeneratedMap)
    assert (m.family, m.seed, m.grid.name) == (family, 5, f"{family}-s5")
    fields = {f.name for f in dataclasses.fields(FAMILIES[family].params_type)}
    assert set(m.params) == fields
    assert json.loads(json.dumps(m.params)) == m.params
    again = generate_map(family, 5, **json.loads(json.dumps(m.params)))
    assert again.grid.free.tobytes() == m.grid.free.tobytes()
    assert m.keep_out.shape == m.grid.shape and m.keep_out.dtype == bool
    if family != "gate-closure":
        assert m.closures == {} and not m.keep_out.any()


def test_rng_is_seed_sequence_of_seed_and_family() -> None:
    a, b = family_rng("maze", 3).integers(1 << 30, size=4), family_rng("rooms", 3).integers(
        1 << 30, size=4)
    assert not np.array_equal(a, b)
    assert np.array_equal(a, family_rng("maze", 3).integers(1 << 30, size=4))


def test_string_values_are_coerced() -> None:
    assert make_params("maze", corridor_width="4").corridor_width == 4
    assert make_params("random", density=" 0.1 ").density == 0.1
    assert make_params("maze", corridor_width=4.0).corridor_width == 4
    a = generate_map("maze", 2, corridor_width="4")
    b = generate_map("maze", 2, corridor_width=4)
    assert a.grid.digest() == b.grid.digest() and isinstance(a.params["corridor_width"], int)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: generate_map("foo", 0), r"unknown map family 'foo' \(choose from: maze, rooms"),
        (lambda: generate_map("maze", 0, x=1), r"unknown parameter 'x' for family 'maze' "
                                                r"\(parameters: cell_size, corridor_width\)"),
        (lambda: generate_map("maze", 0, corridor_width="wide"),
         "parameter 'corridor_width' for family 'maze' must be an integer"),
        (lambda: generate_map("maze", 0, corridor_width=4.5), "must be an integer"),
        (lambda: generate_map("maze", 0, corridor_width=True), "must be an integer"),
        (lambda: generate_map("random", 0, density="lots"), "'density' .* must be a number"),
        (lambda: generate_map("maze", 0, corridor_width=16),
         "parameter 'corridor_width' for family 'maze' must be between 1 and"),
        (lambda: generate_map("random", 0, density=1.5), "'density' .* must be"),
        (lambda: generate_map("rooms", 0, door_min=7), "'door_max' .* must be >= door_min"),
        (lambda: generate_map("maze", 0, 20, 20), "map size 20x20 is too small for family 'maze'"),
        (lambda: generate_map("rooms", 0, 30, 30), "too small for family 'rooms'"),
        (lambda: generate_map("bottleneck", 0, 30, 128), "too small for family 'bottleneck'"),
        (lambda: generate_map("gate-closure", 0, 96, 100), "too small for family 'gate-closure'"),
        (lambda: generate_map("maze", -1), "seed must be a non-negative integer"),
        (lambda: generate_map("maze", 0, 0, 128), "map size must be positive"),
    ],
)
def test_bad_user_values_raise_input_error(call: Callable[[], object], match: str) -> None:
    with pytest.raises(InputError, match=match):
        call()


@settings(max_examples=15, deadline=None)
@given(family=st.sampled_from(NAMES), seed=st.integers(0, 10**6))
def test_any_seed_one_component_and_deterministic(family: str, seed: int) -> None:
    a, b = generate_map(family, seed), generate_map(family, seed)
    assert a.grid.n_components == 1
    assert a.grid.free.tobytes() == b.grid.free.tobytes()
    assert a.params == b.params
