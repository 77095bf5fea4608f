"""Clear errors at every bound (issue 23, item 4): every numeric field of a definition and every
numeric `mira` option has a declared range (`mira.campaign.bounds.BOUNDS`); a value outside it,
or of the wrong type, is one line on stderr naming the field (or option), the value and the
range, exit status 2, no traceback, nothing written.

The fields are enumerated from definitions (every numeric leaf of every shipped one must map to
a declared bound; small definitions built here cover every bound), the options from the `mira`
commands' signatures, so a new field or option without a range fails here."""

from __future__ import annotations

import copy
import inspect
import math
import typing
from pathlib import Path
from types import UnionType

import pytest
import typer.main
import yaml
from _cli import run
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mira.campaign.bounds import BOUNDS, INT64_MAX, Bound, check_option
from mira.campaign.definition import load_definition
from mira.campaign.spec import LIMITS
from mira.cli.app import app
from mira.errors import InputError

REPO = Path(__file__).resolve().parents[2]
MAZE = REPO / "data" / "maps" / "movingai" / "maze"

SETTINGS = settings(max_examples=30, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.function_scoped_fixture,
                                           HealthCheck.too_slow])



@pytest.fixture(autouse=True, scope="module")
def _one_command_tree():
    """Build the click command tree once: typer rebuilds it on every call (40 ms of each of the
    ~1,000 in-process runs here); the commands themselves run as they always do."""
    real, built = typer.main.get_command, {}

    def cached(instance):
        if id(instance) not in built:
            built[id(instance)] = (instance, real(instance))
        return built[id(instance)][1]

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(typer.main, "get_command", cached)
        yield


# ------------------------------------------------------------------- definitions, enumerated

PATROL = {
    "title": "bounds", "factor": "every numeric field",
    "limits": {"run_keys": 1_000_000, "map_cells": 4096 * 4096, "seeds": 10_000,
               "targets": 1_000},
    "protocol": {"deadline_s": 60, "par_factor": 2, "seeds_per_unit": 2, "resamples": 200},
    "maps": {"size": [96, 128], "families": {"bottleneck": {"seeds": [0],
                                                          "params": {"gap_width": 10}}}},
    "missions": {"patterns": ["random"], "n_targets": [4], "per_map": 1, "seed_base": 0,
                 "clearance": 1.5, "min_separation": 6.0},
    "seeds": [0, 1],
    "sequence": {"kind": "patrol", "epochs": 2},
    "algorithms": ["astar"],
    "conditions": [{"label": "a", "node_ceiling": 40, "seeds": 2, "n_targets": 4}],
}
"""Every numeric field of a generated-map definition but the closure's."""

CLOSURE = {
    "title": "bounds", "factor": "closure", "protocol": {"deadline_s": 60, "par_factor": 2},
    "maps": {"families": {"gate-closure": {"seeds": [0]}}},
    "missions": {"patterns": ["cross-zone"], "n_targets": [6], "per_map": 1},
    "seeds": 1, "algorithms": ["astar"],
    "conditions": [{"label": "c", "closure": {"event": "gate-lower", "before_leg": 2}}],
}
"""A closure (mission sequences only, so not in PATROL)."""

SCENARIO = {
    "title": "bounds", "factor": "scenarios", "protocol": {"deadline_s": 60, "par_factor": 2},
    "maps": {"files": [{"path": str(MAZE / "maze-32-32-2.map"), "family": "maze"}]},
    "missions": {"scenarios": [{"path": str(MAZE / "maze-32-32-2-even-1.scen"),
                                "buckets": [0]}],
                 "buckets": [0, 1], "per_bucket": 1},
    "seeds": 1, "algorithms": ["astar"], "conditions": [{"label": "s"}],
}
"""The scenario fields (absolute paths: the file is written elsewhere)."""

ALIASES = {"conditions[].seeds": "seeds", "conditions[].seeds[]": "seeds[]",
           "missions.scenarios[].buckets[]": "missions.buckets[]",
           "missions.scenarios[].buckets": "missions.buckets[]",
           "missions.buckets": "missions.buckets[]", "missions.n_targets": "missions.n_targets[]",
           "maps.families.*[]": "maps.families.*.seeds[]",
           "maps.families.*.seeds": "maps.families.*.seeds[]"}
"""Field paths checked against another path's bound (a scalar where a list may go, the short
`family: [seeds]` form)."""
CHOICES = {"conditions[].n_targets": "missions.n_targets"}
"""Numeric fields whose allowed values are another field's list (the message names it)."""


def _is_number(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _leaves(doc, path=()):
    """(path, value) of every numeric leaf, skipping planner overrides (the planners' own)."""
    if isinstance(doc, dict):
        for k, v in doc.items():
            if k != "overrides":
                yield from _leaves(v, (*path, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield from _leaves(v, (*path, i))
    elif _is_number(doc):
        yield path, doc


def _where(path) -> str:
    """The field path of the messages: `conditions[0].closure.before_leg`."""
    out = ""
    for k in path:
        out += f"[{k}]" if isinstance(k, int) else (f".{k}" if out else str(k))
    return out


def _bound_name(path) -> str:
    """The BOUNDS key of a leaf: items as [], a map family and its parameters as *."""
    parts = []
    for i, k in enumerate(path):
        if isinstance(k, int):
            parts.append("[]")
        elif path[:i] == ("maps", "families") or (len(path) > 4 and i == 4
                                                  and path[3] == "params"):
            parts.append(".*")
        else:
            parts.append(f".{k}" if parts else str(k))
    name = "".join(parts)
    return ALIASES.get(name, name)


def _fields(*docs):
    """(doc, path, where, bound name) of every numeric leaf of docs."""
    return [(doc, path, _where(path), _bound_name(path)) for doc in docs
            for path, _ in _leaves(doc)]


FIELDS = _fields(PATROL, CLOSURE, SCENARIO)


def test_every_numeric_field_of_every_shipped_definition_has_a_declared_range():
    """A new numeric field (in a shipped definition) without a range in BOUNDS fails here."""
    missing = set()
    for path in sorted((REPO / "experiments").glob("*.yaml")):
        for leaf, _ in _leaves(yaml.safe_load(path.read_text())):
            name = _bound_name(leaf)
            if name not in BOUNDS and name not in CHOICES:
                missing.add(f"{path.name}: {_where(leaf)} ({name})")
    assert not missing, missing


def test_the_definitions_here_cover_every_declared_definition_bound():
    declared = {n for n in BOUNDS if not n.startswith("--")}
    assert declared == {name for *_, name in FIELDS if name in BOUNDS}
    assert {name for *_, name in FIELDS} - declared == set(CHOICES)


@pytest.mark.parametrize("doc", [PATROL, CLOSURE, SCENARIO], ids=["patrol", "closure", "scen"])
def test_the_definitions_here_are_valid(tmp_path, doc):
    load_definition(str(_write(tmp_path, doc)))


def _write(tmp_path: Path, doc: dict, name: str = "bounds.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def _set(doc: dict, path, value) -> dict:
    out = copy.deepcopy(doc)
    node = out
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value
    return out


# ---- bad values: out of range, NaN / inf, and wrong types (string, bool, list, float for int)

WRONG_TYPES = st.one_of(st.booleans(), st.text(max_size=12),
                        st.lists(st.integers(0, 9), min_size=1, max_size=3),
                        st.dictionaries(st.text(max_size=3), st.integers(), max_size=1))


def _spells_a_number(v) -> bool:
    try:
        float(v)
    except (TypeError, ValueError):
        return False
    return True


def _bad_yaml_values(b: Bound, limits=LIMITS, list_ok: bool = False,
                     numeric_text_ok: bool = False):
    """Values outside bound b (under limits) or of the wrong type, as YAML can hold them
    (list_ok: a list is another valid form; numeric_text_ok: '3' is read as 3)."""
    high = b.high_for(limits)
    wrong = WRONG_TYPES.filter(lambda v: not (list_ok and isinstance(v, list)) and not (
        numeric_text_ok and isinstance(v, str) and _spells_a_number(v)))
    if b.kind is int:
        return st.one_of(st.integers(max_value=int(b.low) - 1),
                         st.integers(min_value=int(high) + 1),
                         st.floats(),  # 4.0 too: YAML keeps it a float, not an integer
                         wrong)
    return st.one_of(_floats_below(b), _floats_above(high),
                     st.integers(min_value=math.floor(high) + 1),
                     st.integers(max_value=math.ceil(b.low) - (0 if b.low_open else 1)),
                     st.just(math.nan), wrong)


def _floats_below(b: Bound):
    """Floats under the low end (or at it, when open); the end may not be a float."""
    low = float(b.low)
    if low == b.low:
        return st.floats(max_value=low, exclude_max=not b.low_open)
    return st.floats(max_value=low if low < b.low else math.nextafter(low, -math.inf))


def _floats_above(high):
    """Floats over the high end, inf included."""
    top = float(high)
    if top > high:
        return st.floats(min_value=top)
    return st.floats(min_value=top, exclude_min=True)


def _one_error_line(code: int, out: str, err: str, *needles: str) -> str:
    assert code == 2, (code, out, err)
    assert "Traceback" not in err + out
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


@pytest.mark.parametrize(("doc", "path", "where", "name"), FIELDS,
                         ids=[f"{f[2]}" for f in FIELDS])
def test_a_bad_definition_field_is_one_line_naming_field_and_range(tmp_path, capsys, doc, path,
                                                                  where, name):
    counter = iter(range(10**6))

    @SETTINGS
    @given(value=(_bad_yaml_values(BOUNDS[name], list_ok=name == "seeds",
                                   numeric_text_ok=".params." in name) if name in BOUNDS
                  else st.one_of(st.integers().filter(lambda n: n != 4), st.floats(),
                                 WRONG_TYPES)))
    def check(value):
        folder = tmp_path / str(next(counter))
        folder.mkdir()
        src = _write(folder, _set(doc, path, value))
        manifests = folder / "manifests"
        code, out, err = run(["freeze", src, "--manifests-dir", manifests], capsys)
        if name.startswith("maps.families.*.params.") and not _is_number(value):
            # a string or list goes to the family's own check (mira.grid): it names the
            # parameter and what it must be
            _one_error_line(code, out, err, f"{where.rsplit('.', 1)[0]}:", path[-1], "must be")
        elif name in BOUNDS:
            _one_error_line(code, out, err, f"{src}: {where}: must be",
                            BOUNDS[name].range_text(LIMITS))
        else:
            _one_error_line(code, out, err, f"{src}: {where}: must be one of {CHOICES[name]}")
        assert not manifests.exists()

    check()


def test_mission_seeds_past_int64_name_seed_base_and_its_range(tmp_path, capsys):
    doc = _set(_set(PATROL, ("missions", "seed_base"), INT64_MAX), ("missions", "per_map"), 3)
    src = _write(tmp_path, doc)
    code, out, err = run(["freeze", src, "--manifests-dir", tmp_path / "m"], capsys)
    _one_error_line(code, out, err, "missions.seed_base",
                    f"[0, {INT64_MAX - 2:,d}]", str(INT64_MAX))
    ok = _set(doc, ("missions", "seed_base"), INT64_MAX - 2)
    load_definition(str(_write(tmp_path, ok, "ok.yaml")))


@pytest.mark.parametrize(("path", "text", "needles"), [
    (("seeds",), "[0, 18446744073709551616]",
     ("seeds[1]:", "[0, 9,223,372,036,854,775,807]", "18446744073709551616")),
    (("conditions", 0, "node_ceiling"), "1e12",  # YAML 1.1: a string
     ("conditions[0].node_ceiling:", "[1, 16,777,216]", "'1e12'")),
    (("conditions", 0, "node_ceiling"), "1000000000000",
     ("conditions[0].node_ceiling:", "[1, 16,777,216]", "limits.map_cells")),
    (("protocol", "deadline_s"), "-1", ("protocol.deadline_s:", "(0, 86,400]", "got -1")),
    (("missions", "clearance"), ".nan", ("missions.clearance:", "[0, 16,777,216]", "nan")),
    (("missions", "clearance"), "'wide'", ("missions.clearance:", "[0, ", "'wide'")),
    (("sequence", "epochs"), "true", ("sequence.epochs:", "[1, 10,000]", "True")),
    (("missions", "per_map"), "[1, 2]", ("missions.per_map:", "[1, 1,000,000]", "[1, 2]")),
])
def test_the_issue_examples(tmp_path, capsys, path, text, needles):
    src = _write(tmp_path, _set(PATROL, path, "SENTINEL"))
    src.write_text(src.read_text().replace("SENTINEL", text))
    code, out, err = run(["freeze", src, "--manifests-dir", tmp_path / "m"], capsys)
    _one_error_line(code, out, err, str(src), *needles)
    assert not (tmp_path / "m").exists()


# --------------------------------------------------------------------- options, enumerated


def _commands(typer_app, prefix=()):
    """(command path, callback) of every command of the app and its sub-apps."""
    for info in typer_app.registered_commands:
        yield (*prefix, info.name or info.callback.__name__), info.callback
    for group in typer_app.registered_groups:
        yield from _commands(group.typer_instance, (*prefix, group.name))


def _numeric_options():
    """(command, option, parser) of every option whose type is int or float (or optional)."""
    out = []
    for cmd, callback in _commands(app):
        hints = typing.get_type_hints(callback, include_extras=True)
        for pname in inspect.signature(callback).parameters:
            hint = hints[pname]
            base, info = typing.get_args(hint)[:2] if typing.get_origin(hint) is \
                typing.Annotated else (hint, None)
            union = isinstance(base, UnionType) or typing.get_origin(base) is typing.Union
            kinds = set(typing.get_args(base)) if union else {base}
            if kinds - {type(None)} <= {int, float}:
                out.append((cmd, pname, info))
    return out


OPTIONS = _numeric_options()


def _option(pname: str, info) -> tuple[str, object]:
    """The option a parameter is parsed as, and the size budget its parser applies."""
    parser = getattr(info, "parser", None)
    return (getattr(parser, "option", None) or f"--{pname.replace('_', '-')}",
            getattr(parser, "limits", None))


def test_every_numeric_option_is_parsed_within_its_declared_range():
    assert len(OPTIONS) >= 15
    for cmd, pname, info in OPTIONS:
        parser = getattr(info, "parser", None)
        assert parser is not None and hasattr(parser, "option"), (cmd, pname)
        assert parser.option in BOUNDS, (cmd, parser.option)
        assert parser.option in (info.default, *info.param_decls), (cmd, pname)


@pytest.fixture(scope="module")
def a_map(tmp_path_factory):
    from mira.grid.families import generate_map
    from mira.grid.map_files import save_grid

    path = tmp_path_factory.mktemp("map") / "rooms.npy"
    save_grid(generate_map("rooms", 3).grid, path)
    return path


def _argv(cmd: tuple, out: Path, a_map: Path) -> list:
    """A command line that is valid but for the option tested; the campaign commands point at
    a folder without definitions, so nothing would run even if the option were accepted."""
    dirs = ["--experiments-dir", out / "no-experiments", "--manifests-dir", out / "m",
            "--results-dir", out / "r"]
    return {
        ("plan",): ["plan", a_map, "--poses", "5,5;50,60", "--out", out / "p.json",
                    "--plot", out / "p.png"],
        ("maps", "generate"): ["maps", "generate", "rooms", "--out", out / "m.npy"],
        ("missions", "generate"): ["missions", "generate", a_map],
        ("run",): ["run", "smoke", *dirs],
        ("analyze",): ["analyze", "smoke", *dirs],
        ("report",): ["report", "smoke", "--out", out / "r.html", *dirs],
        ("paper",): ["paper", "--experiments", "smoke", *dirs],
    }[cmd]


def _valid_text(b: Bound, text: str, limits) -> bool:
    """The test's own reading of a command-line value: a number of the kind, in range."""
    try:
        value = int(text) if b.kind is int else float(text)
    except ValueError:
        return False
    if b.kind is float and not math.isfinite(value):
        return False
    low_ok = value > b.low if b.low_open else value >= b.low
    return low_ok and value <= b.high_for(limits)


def _bad_texts(b: Bound, limits):
    """Command-line strings outside bound b: numbers out of range, NaN / inf, floats for an
    integer, words, booleans, lists."""
    high = b.high_for(limits)
    numbers = [st.integers(max_value=math.ceil(b.low) - 1), st.integers(min_value=int(high) + 1)]
    if b.kind is int:
        numbers.append(st.floats().map(repr))  # 1.5, 4.0, nan, inf, 1e+16: not integers
    else:
        numbers += [_floats_below(b), _floats_above(high),
                    st.sampled_from(["nan", "inf", "-inf", "NaN", "1e400"])]
    words = st.one_of(st.sampled_from(["true", "false", "[1]", "[1, 2]", "1e12", "0x10", ""]),
                      st.text(max_size=8))
    return st.one_of(*numbers, words).map(str).filter(lambda t: not _valid_text(b, t, limits))


@pytest.mark.parametrize(("cmd", "pname", "info"), OPTIONS,
                         ids=[f"{' '.join(c)} {_option(p, i)[0]}" for c, p, i in OPTIONS])
def test_a_bad_option_value_is_one_line_naming_option_and_range(tmp_path, capsys, a_map, cmd,
                                                                pname, info):
    option, limits = _option(pname, info)
    if option not in BOUNDS:
        pytest.fail(f"mira {' '.join(cmd)} {option}: no declared range in BOUNDS")
    b = BOUNDS[option]
    counter = iter(range(10**6))

    @SETTINGS
    @given(text=_bad_texts(b, limits))
    def check(text):
        out = tmp_path / str(next(counter))
        out.mkdir()
        code, stdout, err = run([*_argv(cmd, out, a_map), f"{option}={text}"], capsys)
        _one_error_line(code, stdout, err, f"mira: error: {option} ",
                        f"must be {b.describe(limits)}")
        assert list(out.iterdir()) == [], list(out.iterdir())

    check()


@pytest.mark.parametrize(("argv", "needles"), [
    (["plan", "MAP", "--poses", "5,5;50,60", "--seed", str(2**64)],
     ("--seed 18446744073709551616:", "[0, 9,223,372,036,854,775,807]")),
    (["plan", "MAP", "--poses", "5,5;50,60", "--ceiling", "1e12"], ("--ceiling 1e12:", "[1, ")),
    (["plan", "MAP", "--poses", "5,5;50,60", "--deadline", "-1"], ("--deadline -1:", "(0, ")),
    (["plan", "MAP", "--poses", "5,5;50,60", "--deadline", "nan"], ("--deadline nan:",)),
    (["run", "smoke", "--jobs", "0"], ("--jobs 0:", "[1, ")),
    (["run", "smoke", "--jobs", "two"], ("--jobs two:", "an integer in [1, ")),
    (["analyze", "smoke", "--resamples", "50"], ("--resamples 50:", "[100, 1,000,000]")),
    (["missions", "generate", "MAP", "--targets", "1001"], ("--targets 1001:", "[1, 1,000]")),
    (["missions", "generate", "MAP", "--clearance", "-1"], ("--clearance -1:", "[0, ")),
    (["maps", "generate", "rooms", "--out", "OUT", "--height", "0"], ("--height 0:", "[1, ")),
    (["maps", "generate", "rooms", "--out", "OUT", "--seed", "true"], ("--seed true:",)),
])
def test_the_issue_examples_on_the_command_line(tmp_path, capsys, a_map, argv, needles):
    argv = [a_map if a == "MAP" else tmp_path / "m.npy" if a == "OUT" else a for a in argv]
    code, out, err = run([*argv, "--manifests-dir", tmp_path / "m"] if argv[0] in (
        "run", "analyze") else argv, capsys)
    _one_error_line(code, out, err, *needles)
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------ valid values unchanged


@SETTINGS
@given(data=st.data())
def test_values_inside_every_range_are_accepted_unchanged(data):
    for option in [n for n in BOUNDS if n.startswith("--")]:
        b = BOUNDS[option]
        high = b.high_for(LIMITS)
        if b.kind is int:
            value = data.draw(st.integers(int(b.low), int(high)))
            assert check_option(option, str(value)) == value
        else:
            value = data.draw(st.floats(b.low, high, exclude_min=b.low_open))
            assert check_option(option, repr(value)) == value
        assert check_option(option, value) == value  # a typed default


def test_the_ends_of_a_range_are_inside_it():
    for name, b in BOUNDS.items():
        high = b.high_for(LIMITS)
        assert b.accepts(high, LIMITS) and b.accepts(int(high) if b.kind is int else high)
        assert b.accepts(b.low) != b.low_open, name
        assert not b.accepts(True) and not b.accepts(math.nan) and not b.accepts("1")
    with pytest.raises(InputError, match=r"^--jobs 0: must be an integer in \[1, "):
        check_option("--jobs", "0")
