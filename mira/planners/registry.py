"""The planner registry: the one place that maps algorithm names to planners."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from mira.errors import InputError
from mira.planners.astar import AStarPlanner
from mira.planners.base import Planner


@dataclass(frozen=True)
class PlannerSpec:
    """A registered algorithm: its name, one-line description, profile and factory."""

    name: str
    description: str
    profile: str
    factory: Callable[[], Planner]


_SPECS: list[PlannerSpec] = [
    PlannerSpec(
        "astar",
        "Grid A*, 8-connected, octile heuristic, no corner cutting (the reference).",
        "default",
        AStarPlanner,
    ),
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


def make_planner(name: str) -> Planner:
    """A fresh planner instance for `name`."""
    return get_spec(name).factory()
