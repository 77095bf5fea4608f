"""The planner registry: the one place that maps algorithm names (and profiles) to planners."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

from mira.errors import InputError
from mira.planners.astar import AStarPlanner
from mira.planners.base import DEFAULT_PROFILE, Planner
from mira.planners.hg_prm import HGPRMPlanner
from mira.planners.iapf import IAPFPlanner
from mira.planners.le_hg_prm import LE_HG_PRM_PROFILES, LEHGPRMPlanner
from mira.planners.mira_prm.config import VARIANTS
from mira.planners.mira_prm.planner import MiraPRMPlanner
from mira.planners.prm import PRMPlanner, PRMRebuildPlanner
from mira.planners.rrt import MMDRRTPlanner, RRTPlanner, RRTStarParams, RRTStarPlanner

ANYTIME_PROFILE = "anytime"
"""MIRA-PRM beyond the paper: an unsolved leg keeps refining until solved, out of nodes or out
of time, and connects with at least PRM*'s k (see MiraConfig.anytime)."""


@dataclass(frozen=True)
class PlannerSpec:
    """A registered algorithm: name, one-line description and its named profiles.

    Its capabilities are not repeated here: they are the class attributes its planners
    declare (`honours_ceiling`, `accepts_updates`), read from the default profile's planner.
    """

    name: str
    description: str
    profiles: dict[str, Callable[[], Planner]]

    @property
    def profile(self) -> str:
        """The default profile's name (the first one listed)."""
        return next(iter(self.profiles))

    @cached_property
    def planner_class(self) -> type:
        """The class of the default profile's planner (where the capabilities are declared)."""
        return type(self.profiles[self.profile]())

    @property
    def honours_ceiling(self) -> bool:
        """True for the roadmap planners a resident-node ceiling binds (PRM family, MIRA-PRM);
        the others are ceiling-exempt and record no ceiling."""
        return bool(self.planner_class.honours_ceiling)

    def bound_ceiling(self, ceiling: int | None) -> int | None:
        """The ceiling that binds these planners and that their records carry: `ceiling`, or
        None for a ceiling-exempt planner (the one home of the exemption)."""
        return ceiling if self.honours_ceiling else None

    @property
    def accepts_updates(self) -> bool:
        """True when the planners take map updates (closures) between legs (MIRA-PRM)."""
        return bool(self.planner_class.accepts_updates)

    def factory(self, profile: str | None = None, overrides: dict | None = None) -> Planner:
        """A fresh planner for `profile` (default: the first), with parameter overrides."""
        profile = profile or self.profile
        try:
            make = self.profiles[profile]
        except KeyError:
            raise InputError(f"unknown profile '{profile}' for algorithm '{self.name}' "
                             f"(choose from: {', '.join(self.profiles)})") from None
        planner = make()
        planner.profile = profile
        if overrides:
            apply_overrides(planner, overrides, self.name)
        return planner


def _parameter_holder(planner: Planner) -> str | None:
    """The dataclass attribute holding the planner's parameters (MIRA's `cfg`, a tree/field
    planner's `params`), or None when they are a dataclass planner's own fields."""
    for attr in ("cfg", "params"):
        if hasattr(planner, attr) and dataclasses.is_dataclass(getattr(planner, attr)):
            return attr
    return None


def parameter_default(planner: Planner, key: str, algorithm: str) -> object:
    """The current value of parameter `key` on `planner` (the one an override replaces).

    Dotted keys reach nested configs ("priors.eps"); InputError naming the key (and the
    unknown name in it) when the planner has no such parameter.
    """
    where = f"algorithm '{algorithm}' override '{key}'"
    path = key.split(".")
    holder = _parameter_holder(planner)
    if holder is None:
        fields = {f.name for f in dataclasses.fields(planner)} if dataclasses.is_dataclass(
            planner) else set()
        if len(path) != 1 or key not in fields:  # declared capabilities are not parameters
            raise InputError(f"{where}: unknown parameter '{key}'")
        return getattr(planner, key)
    obj = getattr(planner, holder)
    for name in path:
        if not dataclasses.is_dataclass(obj) or name not in {f.name for f in
                                                              dataclasses.fields(obj)}:
            raise InputError(f"{where}: unknown parameter '{name}'")
        obj = getattr(obj, name)
    return obj


def _replace_path(obj: object, path: list[str], value: object) -> object:
    """dataclasses.replace along a dotted path ("priors.eps") that parameter_default resolves."""
    name = path[0]
    if len(path) > 1:
        value = _replace_path(getattr(obj, name), path[1:], value)
    elif isinstance(getattr(obj, name), tuple) and isinstance(value, list):
        value = tuple(value)
    return dataclasses.replace(obj, **{name: value})


def apply_overrides(planner: Planner, overrides: dict, algorithm: str) -> None:
    """Set parameters on a fresh planner: MIRA's `cfg`, a tree/field planner's `params`, or a
    dataclass planner's own fields (PRM's `n_nodes`, `k`). Dotted keys reach nested configs."""
    for key, value in sorted(overrides.items()):
        parameter_default(planner, key, algorithm)  # InputError for an unknown parameter
        holder = _parameter_holder(planner)
        if holder is None:
            setattr(planner, key, value)
        else:
            setattr(planner, holder, _replace_path(getattr(planner, holder), key.split("."),
                                                   value))


def _mira_profiles(name: str, config) -> dict[str, Callable[[], Planner]]:
    profiles = {
        DEFAULT_PROFILE: lambda: MiraPRMPlanner(name, config, repair="local"),
        "full-rebuild": lambda: MiraPRMPlanner(name, config, repair="rebuild"),
    }
    if config.feedback:
        profiles[ANYTIME_PROFILE] = lambda: MiraPRMPlanner(
            name, dataclasses.replace(config, anytime=True, connect_star=True), repair="local")
    return profiles


_SPECS: list[PlannerSpec] = [
    PlannerSpec("astar", "Grid A*, 8-connected, octile heuristic, no corner cutting (the "
                "reference).", {DEFAULT_PROFILE: AStarPlanner}),
    PlannerSpec("prm", "PRM: uniform samples, k = 10 nearest, one persistent roadmap per "
                "mission.", {DEFAULT_PROFILE: lambda: PRMPlanner(name="prm", k=10)}),
    PlannerSpec("prm-star", "PRM*: uniform samples, k = ceil(e (1 + 1/2) ln n) nearest, "
                "persistent.", {DEFAULT_PROFILE: lambda: PRMPlanner(name="prm-star", k=None)}),
    PlannerSpec("prm-rebuild", "PRM-Rebuild: a fresh uniform k = 10 PRM for every leg (no "
                "reuse).", {DEFAULT_PROFILE: lambda: PRMRebuildPlanner(name="prm-rebuild",
                                                                        k=10)}),
    PlannerSpec("hg-prm", "HG-PRM: per-query heuristic-guided sampling layers, dynamic k and "
                "dynamic-weight A* (2D adaptation; ceiling-exempt).",
                {DEFAULT_PROFILE: HGPRMPlanner}),
    PlannerSpec("le-hg-prm", "LE-HG-PRM: HG-PRM plus door/junction/aisle structure nodes and "
                "edges, rebuilt per query (2D adaptation; ceiling-exempt).",
                {name: (lambda n=name: LEHGPRMPlanner.for_profile(n))
                 for name in LE_HG_PRM_PROFILES}),
    PlannerSpec("rrt", "RRT: a goal-biased tree per leg (eta 6, p_goal 0.10, <= 5000 "
                "iterations).", {DEFAULT_PROFILE: RRTPlanner}),
    PlannerSpec("rrt-star", "RRT*: parent choice and rewiring in a shrinking radius, anytime "
                "(8000 iterations per leg).",
                {DEFAULT_PROFILE: RRTStarPlanner,
                 "n2000": lambda: RRTStarPlanner(RRTStarParams(n_iter=2000))}),
    PlannerSpec("mmd-rrt", "MMD-RRT: multi-mode sampling with obstacle-density-adaptive steps "
                "(2D adaptation).", {DEFAULT_PROFILE: MMDRRTPlanner}),
    PlannerSpec("iapf", "IAPF: potential field with tangent-target local-minimum escape and "
                "adaptive steps (2D adaptation).", {DEFAULT_PROFILE: IAPFPlanner}),
    *[PlannerSpec(v.name, v.description, _mira_profiles(v.name, v.config)) for v in VARIANTS],
]

REGISTRY: dict[str, PlannerSpec] = {spec.name: spec for spec in _SPECS}


def algorithm_names() -> list[str]:
    """Registered algorithm names, in registry order."""
    return list(REGISTRY)


def get_spec(name: str) -> PlannerSpec:
    """Look up an algorithm; InputError listing the choices when unknown."""
    try:
        return REGISTRY[name]
    except KeyError:
        raise InputError(
            f"unknown algorithm '{name}' (choose from: {', '.join(algorithm_names())})"
        ) from None


def bound_ceiling(name: str, ceiling: int | None) -> int | None:
    """`PlannerSpec.bound_ceiling` by name; an unknown name keeps the ceiling (so a record of
    an algorithm no longer registered still says what it was run with)."""
    spec = REGISTRY.get(name)
    return ceiling if spec is None else spec.bound_ceiling(ceiling)


def supports_updates(name: str) -> bool:
    """True when the algorithm accepts map updates between legs (the MIRA-PRM family)."""
    return get_spec(name).accepts_updates


def make_planner(name: str, profile: str | None = None,
                 overrides: dict | None = None) -> Planner:
    """A fresh planner instance for `name` (and profile, and parameter overrides)."""
    return get_spec(name).factory(profile, overrides)
