"""The planner registry: the one place that maps algorithm names (and profiles) to planners."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from mira.errors import InputError
from mira.planners.astar import AStarPlanner
from mira.planners.base import Planner
from mira.planners.mira_prm.config import VARIANTS
from mira.planners.mira_prm.planner import MiraPRMPlanner
from mira.planners.prm import PRMPlanner, PRMRebuildPlanner

DEFAULT_PROFILE = "default"


@dataclass(frozen=True)
class PlannerSpec:
    """A registered algorithm: name, one-line description and its named profiles."""

    name: str
    description: str
    profiles: dict[str, Callable[[], Planner]]

    @property
    def profile(self) -> str:
        """The default profile's name (the first one listed)."""
        return next(iter(self.profiles))

    def factory(self, profile: str | None = None) -> Planner:
        """A fresh planner for `profile` (default: the first)."""
        profile = profile or self.profile
        try:
            make = self.profiles[profile]
        except KeyError:
            raise InputError(f"unknown profile '{profile}' for algorithm '{self.name}' "
                             f"(choose from: {', '.join(self.profiles)})") from None
        planner = make()
        planner.profile = profile
        return planner


def _mira_profiles(name: str, config) -> dict[str, Callable[[], Planner]]:
    return {
        DEFAULT_PROFILE: lambda: MiraPRMPlanner(name, config, repair="local"),
        "full-rebuild": lambda: MiraPRMPlanner(name, config, repair="rebuild"),
    }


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


def supports_updates(name: str) -> bool:
    """True when the algorithm accepts map updates between legs (the MIRA-PRM family)."""
    return isinstance(get_spec(name).factory(), MiraPRMPlanner)


def make_planner(name: str, profile: str | None = None) -> Planner:
    """A fresh planner instance for `name` (and profile)."""
    return get_spec(name).factory(profile)
