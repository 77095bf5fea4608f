"""Planner parameters as declared data (mira.planners.parameters): every parameter of every
registered planner has a type, a default and a range, an override is checked against it, and
`mira algorithms NAME` lists them."""

from __future__ import annotations

import math

import pytest
from _cli import run
from hypothesis import given, settings
from hypothesis import strategies as st

from mira.errors import InputError
from mira.planners.parameters import declared_parameters
from mira.planners.registry import REGISTRY, make_planner

CASES = [(name, profile) for name, spec in REGISTRY.items() for profile in spec.profiles]
NUMERIC = [(name, p.name) for name in ("prm", "mira-prm", "rrt", "iapf", "le-hg-prm")
           for p in declared_parameters(make_planner(name)).values()
           if p.kind in ("int", "float") and not p.optional]


@pytest.mark.parametrize(("name", "profile"), CASES)
def test_every_parameter_declares_a_range_that_holds_its_default(name, profile):
    for p in declared_parameters(REGISTRY[name].factory(profile)).values():
        assert p.range_text()
        if p.choices is not None:
            assert p.default in p.choices or (p.optional and p.default is None)
        elif p.default is not None:
            values = p.default if isinstance(p.default, tuple) else (p.default,)
            assert all(p.low <= v <= p.high for v in values), (p.name, p.default)


@settings(max_examples=60, deadline=None)
@given(case=st.sampled_from(NUMERIC), above=st.booleans(),
       excess=st.floats(1e-3, 1e6, allow_nan=False))
def test_an_override_outside_its_range_is_refused_naming_the_range(case, above, excess):
    name, key = case
    p = declared_parameters(make_planner(name))[key]
    value = p.high + excess if above else p.low - excess
    if p.kind == "int":
        value = math.floor(value) if not above else math.ceil(value)
        if p.low <= value <= p.high:
            return
    with pytest.raises(InputError) as info:
        make_planner(name, None, {key: value})
    assert f"override '{key}'" in str(info.value) and p.range_text() in str(info.value)


@pytest.mark.parametrize(("name", "key"), NUMERIC[:12])
def test_an_override_inside_its_range_is_taken(name, key):
    p = declared_parameters(make_planner(name))[key]
    value = p.low if p.kind == "float" else int(p.low)
    planner = make_planner(name, None, {key: value})
    assert declared_parameters(planner)[key].default == value


def test_wrong_types_and_unknown_names_are_one_clear_error():
    for overrides, words in (({"k": "ten"}, "must be an integer in [1, 4,096]"),
                             ({"neighbours": "all"}, "one of 'candidates', 'accepted'"),
                             ({"kk": 3}, "unknown parameter 'kk' (its parameters: k, n_nodes")):
        with pytest.raises(InputError, match=None) as info:
            make_planner("prm", None, overrides)
        assert words in str(info.value)


def test_algorithms_name_lists_profiles_and_parameters(capsys):
    code, out, _ = run(["algorithms", "prm"], capsys)
    assert code == 0
    assert "k = 10 nearest" in out.splitlines()[0]          # the description reads the default
    assert any(line.split()[:3] == ["k", "int", "10"] for line in out.splitlines())
