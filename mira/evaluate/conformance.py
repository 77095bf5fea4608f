"""The planner contract as a kit: `check_planner(target)` runs every rule on every profile of a
planner and says, per rule, pass, fail (with the reason) or skip (with why).

A target is a registered algorithm (built-in or an installed entry point), a plug-in class
`module:Class` / `file.py:Class`, or an external JSON Lines program given as `command`. Every
run is on one tiny map: 16 x 20 free cells, a wall down column 10 with a gap in rows 6-9, and
three poses on alternating sides, so both legs go through the gap. A planner author calls it
from a test (`conformance_params` + `assert_rule` parametrise one pytest case per profile and
rule) or runs `mira check-planner TARGET`; the built-ins pass it in the project's own tests.
"""

from __future__ import annotations

import dataclasses
import inspect
import time
import unittest
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mira.errors import InputError
from mira.grid.occupancy import OccupancyGrid
from mira.planners.base import Budget, MapUpdate, MissionResult
from mira.planners.geometry.collision import greedy_shortcut
from mira.planners.parameters import declared_parameters
from mira.planners.registry import PlannerSpec, get_spec, parameter_default, resolve_planner
from mira.util.protocol import COUNTER_FIELDS, STATUS_OK, STATUSES
from mira.validate.validator import validate_mission

SEED = 7
CEILING = 20
DEADLINE_S = 30.0
"""The deadline of every run but the deadline rule's: far beyond what the tiny map needs."""
SHORT_DEADLINE_S = 0.25
GRACE_S = 1.0
"""The deadline rule: a planner given SHORT_DEADLINE_S returns within it plus GRACE_S."""
CAPABILITIES = ("honours_ceiling", "accepts_updates")
POSES = np.array([[2, 2], [13, 17], [3, 4]], dtype=np.int64)
CLOSED = np.array([[7, 10], [8, 10]], dtype=np.int64)
"""Closed before leg 1 by the updates rule: the middle of the gap."""
PASS, FAIL, SKIP = "pass", "fail", "skip"


def tiny_grid() -> OccupancyGrid:
    """A fresh (cache-free) copy of the contract's map: a wall with a 4-cell gap."""
    free = np.ones((16, 20), dtype=bool)
    free[:, 10] = False
    free[6:10, 10] = True
    return OccupancyGrid(free, name="conformance")


class RuleFailed(AssertionError):
    """A rule's check found a breach (its message is the reason)."""


class RuleSkipped(Exception):
    """A rule does not apply to this planner (its message says why)."""


@dataclass(frozen=True)
class RuleResult:
    """One rule on one profile: pass, fail or skip, and the reason for the last two."""

    rule: str
    profile: str
    outcome: str
    reason: str = ""

    @property
    def passed(self) -> bool:
        """True unless the rule failed (a skip is not a breach)."""
        return self.outcome != FAIL


@dataclass
class Subject:
    """One profile of one planner under test, with its runs cached (rules share them)."""

    spec: PlannerSpec
    profile: str
    _runs: dict = field(default_factory=dict)

    def planner(self, overrides: dict | None = None) -> Any:
        """A fresh planner of this profile."""
        return self.spec.factory(self.profile, overrides)

    def run(self, ceiling: int | None = None, updates: Sequence[MapUpdate] = (),
            deadline_s: float = DEADLINE_S, cached: bool = True) -> MissionResult:
        """One run on a fresh tiny map, seed SEED (prepare() first, untimed, as campaigns do)."""
        key = (ceiling, tuple(u.before_leg for u in updates), deadline_s)
        if cached and key in self._runs:
            return self._runs[key]
        planner = self.planner()
        prepare = getattr(planner, "prepare", None)
        if callable(prepare):
            prepare()
        result = planner.plan_mission(tiny_grid(), POSES, np.random.default_rng(SEED),
                                      Budget(ceiling), time.perf_counter() + deadline_s,
                                      updates=updates)
        if cached:
            self._runs[key] = result
        return result


def _require(ok: bool, reason: str) -> None:
    if not ok:
        raise RuleFailed(reason)


def _fingerprint(result: MissionResult) -> tuple:
    """Everything the same seed must reproduce: status, reasons, legs and counters."""
    legs = tuple((leg.success, leg.failure_reason, leg.waypoints.tolist(), leg.collision_checks,
                  leg.search_expansions, leg.nodes_added) for leg in result.legs)
    return result.status, result.failure_reason, legs, result.counters_dict()


def rule_capabilities(sub: Subject) -> None:
    """Capabilities are bool class attributes (not settable fields), and plan_mission takes
    `updates` with the default ()."""
    planner = sub.planner()
    cls = type(planner)
    for attr in CAPABILITIES:
        _require(isinstance(getattr(cls, attr, None), bool),
                 f"{cls.__name__}.{attr} must be a bool class attribute")
        if dataclasses.is_dataclass(planner):
            _require(attr not in {f.name for f in dataclasses.fields(planner)},
                     f"{cls.__name__}.{attr} is a dataclass field; declare it ClassVar[bool]")
    for attr in CAPABILITIES:  # the registry reads them from the planner: one home
        _require(getattr(sub.spec, attr) == getattr(planner, attr),
                 f"the registry's {attr} differs from the planner's")
    _require(callable(getattr(planner, "plan_mission", None)),
             f"{cls.__name__} has no plan_mission(grid, poses, rng, budget, deadline, updates)")
    updates = inspect.signature(planner.plan_mission).parameters.get("updates")
    _require(updates is not None and updates.default == (),
             "plan_mission must take `updates` with the default ()")


def rule_profiles(sub: Subject) -> None:
    """The profile builds a planner that knows its profile name."""
    planner = sub.planner()
    _require(getattr(planner, "profile", None) == sub.profile,
             f"planner.profile is {getattr(planner, 'profile', None)!r}, not {sub.profile!r}")


def rule_parameters(sub: Subject) -> None:
    """Every declared parameter (mira.planners.parameters) reads back its value and an
    override with that value builds; an unknown name and an out-of-range value are refused,
    naming the parameters and the range."""
    planner = sub.planner()
    params = declared_parameters(planner)
    if not params:
        raise RuleSkipped("declares no parameters")
    for key, p in params.items():
        try:
            _require(parameter_default(planner, key, sub.spec.name) == p.default,
                     f"parameter {key!r} does not read back its value")
            sub.planner({key: list(p.default) if isinstance(p.default, tuple) else p.default})
        except InputError as exc:
            raise RuleFailed(f"parameter {key!r}: {exc}") from None
    try:
        sub.planner({"no_such_parameter": 1})
    except InputError as exc:
        _require("no_such_parameter" in str(exc), f"an unknown override's error: {exc}")
    else:
        raise RuleFailed("an unknown override 'no_such_parameter' was accepted")
    bounded = [p for p in params.values() if p.high is not None and p.kind in ("int", "float")]
    if bounded:
        p = bounded[0]
        try:
            sub.planner({p.name: p.high * 2 + 1})
        except InputError as exc:
            _require(p.range_text() in str(exc), f"an out-of-range override's error: {exc}")
        else:
            raise RuleFailed(f"{p.name} = {p.high * 2 + 1} accepted outside {p.range_text()}")


def rule_determinism(sub: Subject) -> None:
    """The same seed gives the same status, legs, counters and failure reasons (unless the
    planner declares `reproducible = False`, as time-limited optimisers do)."""
    if not getattr(type(sub.planner()), "reproducible", True):
        raise RuleSkipped("declares reproducible = False (time-limited: how far it grows "
                          "depends on the machine)")
    first, second = sub.run(), sub.run(cached=False)
    _require(_fingerprint(first) == _fingerprint(second),
             "two runs with the same seed differ (status, legs or counters)")


def rule_result_shape(sub: Subject) -> None:
    """A known status, a failure reason exactly when not ok, every counter a non-negative int,
    one leg result per leg."""
    result = sub.run()
    _require(result.status in STATUSES, f"status {result.status!r} is not one of {STATUSES}")
    _require((result.failure_reason is None) == (result.status == STATUS_OK),
             f"status {result.status!r} with failure reason {result.failure_reason!r}")
    counters = result.counters_dict()
    _require(tuple(counters) == COUNTER_FIELDS,
             f"counters {tuple(counters)} are not {COUNTER_FIELDS}")
    for key, value in counters.items():
        _require(isinstance(value, int) and not isinstance(value, bool) and value >= 0,
                 f"counter {key} = {value!r} is not a non-negative int")
    _require(len(result.legs) == len(POSES) - 1,
             f"{len(result.legs)} leg results for {len(POSES) - 1} legs (no deadline pressure)")
    for j, leg in enumerate(result.legs):
        _require(leg.success == (leg.failure_reason is None),
                 f"leg {j}: success {leg.success} with failure reason {leg.failure_reason!r}")


def rule_legs(sub: Subject) -> None:
    """Each delivered leg is int64 (n, 2) cells from its pose to the next, collision-free under
    the validator, and a fixed point of the common shortcut (unless it declares otherwise)."""
    result = sub.run()
    grid = tiny_grid()
    solved = [j for j, leg in enumerate(result.legs) if leg.success]
    if not solved:
        raise RuleSkipped("solved no leg of the tiny mission: nothing to check")
    shortcut = getattr(sub.planner(), "delivers_shortcut", True)
    for j in solved:
        wp = result.legs[j].waypoints
        _require(isinstance(wp, np.ndarray) and wp.dtype == np.int64 and wp.ndim == 2
                 and wp.shape[1] == 2, f"leg {j}: waypoints must be an int64 (n, 2) array")
        _require(np.array_equal(wp[0], POSES[j]) and np.array_equal(wp[-1], POSES[j + 1]),
                 f"leg {j} runs {wp[0].tolist()} -> {wp[-1].tolist()}, not "
                 f"{POSES[j].tolist()} -> {POSES[j + 1].tolist()}")
        inside = ((wp >= 0) & (wp < np.array(grid.shape))).all()
        _require(bool(inside), f"leg {j} leaves the map")
        report = validate_mission(grid, POSES[j:j + 2], [wp])
        _require(report.valid, f"leg {j} is not collision-free: {report}")
        if shortcut:
            again, _ = greedy_shortcut(grid.free, np.ascontiguousarray(wp))
            _require(np.array_equal(again, wp), f"leg {j} is not a fixed point of the common "
                     "shortcut (declare delivers_shortcut = False if that is intended)")


def rule_ceiling(sub: Subject) -> None:
    """A planner that honours the ceiling keeps at most CEILING nodes resident under it."""
    if not sub.spec.honours_ceiling:
        raise RuleSkipped("ceiling-exempt (honours_ceiling is False)")
    resident = sub.run(ceiling=CEILING).counters.nodes_resident_max
    _require(0 < resident <= CEILING,
             f"nodes_resident_max {resident} under a ceiling of {CEILING}")


def rule_deadline(sub: Subject) -> None:
    """Given a deadline SHORT_DEADLINE_S away, plan_mission returns within GRACE_S after it."""
    t0 = time.perf_counter()
    sub.run(deadline_s=SHORT_DEADLINE_S, cached=False)
    took = time.perf_counter() - t0
    _require(took <= SHORT_DEADLINE_S + GRACE_S,
             f"returned {took:.2f} s after a call whose deadline was {SHORT_DEADLINE_S:g} s away "
             f"(allowed: {GRACE_S:g} s past it)")


def rule_updates(sub: Subject) -> None:
    """A closure before leg 1 is taken (one event, each leg valid on the map it was planned
    on), or, by a planner that does not accept updates, refused with ValueError."""
    closure = MapUpdate(1, CLOSED, "gap-middle")
    if not sub.spec.accepts_updates:
        try:
            sub.run(updates=[closure], cached=False)
        except ValueError:
            return
        raise RuleFailed("accepts_updates is False but a map update was not refused with "
                         "ValueError (mira.planners.base.check_updates)")
    result = sub.run(updates=[closure], cached=False)
    _require([e.get("leg") for e in result.events] == [1],
             f"events {[e.get('leg') for e in result.events]} for one closure before leg 1")
    grid = tiny_grid()
    maps = (grid, grid.with_blocked(CLOSED))
    for j, leg in enumerate(result.legs):
        if leg.success:
            _require(validate_mission(maps[j], POSES[j:j + 2], [leg.waypoints]).valid,
                     f"leg {j} is not valid on the map it was planned on")


RULES: dict[str, Callable[[Subject], None]] = {
    "capabilities": rule_capabilities,
    "profiles": rule_profiles,
    "parameters": rule_parameters,
    "determinism": rule_determinism,
    "result-shape": rule_result_shape,
    "legs": rule_legs,
    "ceiling": rule_ceiling,
    "deadline": rule_deadline,
    "updates": rule_updates,
}
"""The contract's rules in the order they run (each one's docstring is its statement)."""


def run_rule(sub: Subject, rule: str) -> RuleResult:
    """One rule on one subject; an exception the planner raised is a failure naming it."""
    try:
        RULES[rule](sub)
    except RuleSkipped as exc:
        return RuleResult(rule, sub.profile, SKIP, str(exc))
    except RuleFailed as exc:
        return RuleResult(rule, sub.profile, FAIL, str(exc))
    except Exception as exc:  # noqa: BLE001 - a crashing planner fails the rule, it is reported
        return RuleResult(rule, sub.profile, FAIL, f"raised {type(exc).__name__}: {exc}")
    return RuleResult(rule, sub.profile, PASS)


def planner_spec(target: str, command: str | None = None,
                 base_dir: Path | str = ".") -> PlannerSpec:
    """The spec of a target: an algorithm name, `module:Class` / `file.py:Class`, or (with
    `command`) an external program."""
    return get_spec(resolve_planner(target, command, base_dir))


def _warm(spec: PlannerSpec, profiles: Sequence[str]) -> None:
    """Compile the shared kernels (and a built-in's own code) before any rule runs, as a
    campaign worker does, so no rule's run pays for JIT compilation."""
    from mira.warmup import warm_up

    warm_up([] if spec.plugin is not None else [(spec.name, p) for p in profiles])


def check_planner(target: str, command: str | None = None, profiles: Sequence[str] | None = None,
                  rules: Sequence[str] | None = None,
                  base_dir: Path | str = ".") -> list[RuleResult]:
    """Every rule (or `rules`) on every profile (or `profiles`) of a target."""
    spec = planner_spec(target, command, base_dir)
    unknown = [r for r in rules or () if r not in RULES]
    if unknown:
        raise InputError(f"unknown rule {unknown[0]!r} (rules: {', '.join(RULES)})")
    chosen = list(profiles or spec.profiles)
    for profile in chosen:
        spec.factory(profile)  # InputError naming the profiles when it is not one
    _warm(spec, chosen)
    out = []
    for profile in chosen:
        sub = Subject(spec, profile)
        out.extend(run_rule(sub, rule) for rule in rules or RULES)
    return out


def conformance_params(target: str | None, command: str | None = None,
                       base_dir: Path | str = ".") -> list[tuple]:
    """(target, command, profile, rule), one per profile and rule, for
    `@pytest.mark.parametrize(("target", "command", "profile", "rule"), ..., ids=...)` with
    `conformance_ids` and `assert_rule` (no pytest import here: the kit ships without it)."""
    spec = planner_spec(target, command, base_dir)
    return [(target, command, profile, rule) for profile in spec.profiles for rule in RULES]


def conformance_ids(target: str | None, command: str | None = None,
                    base_dir: Path | str = ".") -> list[str]:
    """Test ids for `conformance_params`: algorithm/profile/rule."""
    spec = planner_spec(target, command, base_dir)
    return [f"{spec.name}/{profile}/{rule}" for profile in spec.profiles for rule in RULES]


_SUBJECTS: dict[tuple, Subject] = {}


def assert_rule(target: str | None, command: str | None, profile: str, rule: str,
                base_dir: Path | str = ".") -> None:
    """One rule as a test: AssertionError with the reason on failure, a skip (unittest's
    SkipTest, which pytest reports as skipped) when it does not apply; runs are shared between
    the rules of one profile."""
    key = (target, command, profile, str(base_dir))
    sub = _SUBJECTS.get(key)
    if sub is None:
        spec = planner_spec(target, command, base_dir)
        _warm(spec, [profile])
        sub = _SUBJECTS[key] = Subject(spec, profile)
    res = run_rule(sub, rule)
    if res.outcome == SKIP:
        raise unittest.SkipTest(res.reason)
    assert res.passed, f"{rule} ({profile}): {res.reason}"
