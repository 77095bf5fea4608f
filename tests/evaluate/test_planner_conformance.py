"""The planner contract (mira.evaluate.conformance), run on every registered algorithm and
profile, the installed entry points (the OMPL adapters), the examples and a broken example;
like scikit-learn's check_estimator, a planner added to the registry is covered without a new
test."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest
from _cli import run

from mira.evaluate.conformance import (
    CLOSED,
    FAIL,
    POSES,
    RULES,
    assert_rule,
    check_planner,
    conformance_ids,
    conformance_params,
    tiny_grid,
)
from mira.planners.registry import REGISTRY, entry_points
from mira.validate.validator import validate_mission

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
OMPL_ADAPTERS = ("ompl-prm", "ompl-prm-star", "ompl-rrt-connect", "ompl-rrt-star",
                 "ompl-bit-star")
HAVE_OMPL = importlib.util.find_spec("ompl") is not None
PROGRAM = f"python3 {EXAMPLES / 'straight_line_planner.py'}"

TARGETS = [*REGISTRY, *(name for name in entry_points() if HAVE_OMPL or
                        not name.startswith("ompl-"))]
CASES = [p for name in TARGETS for p in conformance_params(name)]
CASE_IDS = [i for name in TARGETS for i in conformance_ids(name)]
EXAMPLE = f"{EXAMPLES / 'python_planner.py'}:DirectPlanner"
EXAMPLE_CASES = [*conformance_params(EXAMPLE), *conformance_params(None, PROGRAM)]
EXAMPLE_IDS = [*conformance_ids(EXAMPLE), *conformance_ids(None, PROGRAM)]


@pytest.mark.parametrize(("target", "command", "profile", "rule"), CASES, ids=CASE_IDS)
def test_every_registered_planner_conforms(target, command, profile, rule):
    assert_rule(target, command, profile, rule)


@pytest.mark.parametrize(("target", "command", "profile", "rule"), EXAMPLE_CASES,
                         ids=EXAMPLE_IDS)
def test_the_example_plugins_conform(target, command, profile, rule):
    assert_rule(target, command, profile, rule)


@pytest.mark.skipif(not HAVE_OMPL, reason="the ompl extra is not installed")
def test_the_ompl_adapters_are_among_the_checked_planners():
    assert set(OMPL_ADAPTERS) <= set(TARGETS)


def test_a_broken_planner_fails_the_rule_it_breaks_and_only_that_one():
    results = check_planner(f"{EXAMPLES / 'broken_planner.py'}:ShortPlanner")
    failed = {r.rule for r in results if r.outcome == FAIL}
    assert failed == {"legs"}
    reason = next(r.reason for r in results if r.rule == "legs")
    assert "leg 0 runs [2, 2] -> [12, 16], not [2, 2] -> [13, 17]" in reason


def test_every_rule_is_checked_on_every_profile():
    results = check_planner("mira-prm")
    assert [(r.profile, r.rule) for r in results] == [
        (p, rule) for p in REGISTRY["mira-prm"].profiles for rule in RULES]


def test_the_updates_rule_closes_a_cell_the_straight_leg_needs():
    """The closure really bites: without it the straight leg 1 is valid, with it not."""
    grid = tiny_grid()
    straight = np.array([POSES[1], POSES[2]])
    assert validate_mission(grid, POSES[1:], [straight]).valid
    assert not validate_mission(grid.with_blocked(CLOSED), POSES[1:], [straight]).valid


def test_check_planner_command_reports_each_rule_and_fails_on_a_breach(capsys):
    code, out, err = run(["check-planner", f"{EXAMPLES / 'python_planner.py'}:DirectPlanner",
                          "--profile", "default"], capsys)
    assert code == 0, err
    assert out.splitlines()[-1].endswith("8 passed, 0 failed, 1 skipped")
    code, out, _ = run(["check-planner", f"{EXAMPLES / 'broken_planner.py'}:ShortPlanner"],
                       capsys)
    assert code == 1
    assert any(line.startswith("fail  default/legs  leg 0 runs") for line in out.splitlines())
    code, out, _ = run(["check-planner", "prm", "--rule", "ceiling", "--json"], capsys)
    doc = json.loads(out)
    assert code == 0 and doc["failed"] == 0
    assert [r["rule"] for r in doc["results"]] == ["ceiling"]


def test_check_planner_refuses_an_unknown_rule_or_no_planner(capsys):
    for argv, word in ((["check-planner", "prm", "--rule", "nope"], "unknown rule 'nope'"),
                       (["check-planner"], "name a planner")):
        code, _, err = run(argv, capsys)
        assert code == 2 and word in err and "Traceback" not in err
