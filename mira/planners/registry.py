"""The planner registry: the one place that maps algorithm names (and profiles) to planners.

The built-in planners are listed here; plug-ins (`mira.planners.plugins`) join at run time: a
class named `module:Class`, an installed package's entry point in the group `mira.planners`
(looked up by name on first use), or an external program over JSON Lines. A plug-in cannot
take a built-in's name.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

from mira.errors import InputError
from mira.planners.astar import AStarPlanner
from mira.planners.base import DEFAULT_PROFILE, Planner
from mira.planners.hg_prm import HGPRMPlanner
from mira.planners.iapf import IAPFPlanner
from mira.planners.le_hg_prm import LE_HG_PRM_PROFILES, LEHGPRMPlanner
from mira.planners.mira_prm.config import VARIANTS
from mira.planners.mira_prm.planner import MiraPRMPlanner
from mira.planners.parameters import checked_overrides, declared_parameters, parameter_holder
from mira.planners.plugins import (
    KIND_COMMAND,
    KIND_ENTRY,
    KIND_ENTRY_POINT,
    PluginRef,
    class_version,
    command_ref,
    entry_point_source,
    entry_points,
    is_entry_target,
    load_class,
    load_entry_point,
)
from mira.planners.prm import PRMPlanner, PRMRebuildPlanner
from mira.planners.rrt import MMDRRTPlanner, RRTPlanner, RRTStarParams, RRTStarPlanner
from mira.util.protocol import PAPER_PROFILE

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
    plugin: PluginRef | None = None
    """A plug-in's identity (None for a built-in planner)."""
    source: str = "built-in"
    """Where the planner comes from (`mira algorithms`)."""

    def describe(self) -> str:
        """The one-line description, its `{parameter}` fields filled from the default
        profile's declared parameters (so a default is stated in one place)."""
        if "{" not in self.description:
            return self.description
        params = declared_parameters(self.profiles[self.profile]())
        try:
            return self.description.format_map({k: p.default for k, p in params.items()})
        except (KeyError, ValueError, IndexError):  # a plug-in's text with its own braces
            return self.description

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
        the others are ceiling-exempt and record no ceiling. An external program's is
        declared in its definition entry (`honours_ceiling`), since it has no class."""
        if self.plugin is not None and self.plugin.honours_ceiling is not None:
            return self.plugin.honours_ceiling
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
        if self.plugin is not None:
            planner.name = self.name
        if overrides:
            apply_overrides(planner, overrides, self.name)
        return planner


def parameter_default(planner: Planner, key: str, algorithm: str) -> object:
    """The current value of parameter `key` on `planner` (the one an override replaces).

    Dotted keys reach nested configs ("priors.eps"); InputError naming the planner's
    parameters when it has no such one (`mira.planners.parameters`).
    """
    params = declared_parameters(planner)
    if key not in params:
        raise InputError(f"algorithm '{algorithm}' override '{key}': unknown parameter "
                         f"'{key}' (its parameters: {', '.join(params) or 'none'})")
    return params[key].default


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
    dataclass planner's own fields (PRM's `n_nodes`, `k`). Dotted keys reach nested configs;
    each value is checked against the declared parameter (`parameters.checked_overrides`)."""
    holder, _ = parameter_holder(planner)
    for key, value in checked_overrides(planner, overrides, algorithm).items():
        if holder is None:
            setattr(planner, key, value)
        else:
            setattr(planner, holder, _replace_path(getattr(planner, holder), key.split("."),
                                                   value))


def _mira_profiles(name: str, config) -> dict[str, Callable[[], Planner]]:
    """A MIRA-PRM variant's profiles: `default` (region-graph guides, and with feedback the
    anytime continuation), `paper` (the paper's reading), `full-rebuild` (the paper's reading
    with Exp.5's rebuild control) and, with feedback, `anytime`."""
    default = dataclasses.replace(config, multires=True, region_guides=True,
                                  anytime=config.feedback)
    profiles = {
        DEFAULT_PROFILE: lambda: MiraPRMPlanner(name, default, repair="local"),
        PAPER_PROFILE: lambda: MiraPRMPlanner(name, config, repair="local"),
        "full-rebuild": lambda: MiraPRMPlanner(name, config, repair="rebuild"),
    }
    if config.feedback:
        profiles[ANYTIME_PROFILE] = lambda: MiraPRMPlanner(
            name, dataclasses.replace(config, anytime=True, connect_star=True), repair="local")
    return profiles


_SPECS: list[PlannerSpec] = [
    PlannerSpec("astar", "Grid A*, 8-connected, octile heuristic, no corner cutting (the "
                "reference; profile grid: the grid path without the shortcut).",
                {DEFAULT_PROFILE: AStarPlanner, "grid": lambda: AStarPlanner(shortcut=False)}),
    PlannerSpec("prm", "PRM: uniform samples, k = {k} nearest, one persistent roadmap per "
                "mission.", {DEFAULT_PROFILE: lambda: PRMPlanner(name="prm")}),
    PlannerSpec("prm-star", "PRM*: uniform samples, k = ceil(e (1 + 1/2) ln n) nearest, "
                "persistent.", {DEFAULT_PROFILE: lambda: PRMPlanner(name="prm-star", k=None)}),
    PlannerSpec("prm-rebuild", "PRM-Rebuild: a fresh uniform k = {k} PRM for every leg (no "
                "reuse).", {DEFAULT_PROFILE: PRMRebuildPlanner}),
    PlannerSpec("hg-prm", "HG-PRM: per-query heuristic-guided sampling layers, dynamic k and "
                "dynamic-weight A* (2D adaptation; ceiling-exempt).",
                {DEFAULT_PROFILE: HGPRMPlanner}),
    PlannerSpec("le-hg-prm", "LE-HG-PRM: HG-PRM plus door/junction/aisle structure nodes and "
                "edges, rebuilt per query (2D adaptation; ceiling-exempt).",
                {name: (lambda n=name: LEHGPRMPlanner.for_profile(n))
                 for name in LE_HG_PRM_PROFILES}),
    PlannerSpec("rrt", "RRT: a goal-biased tree per leg (eta {eta:g}, p_goal {p_goal:.2f}, <= "
                "{max_iter} iterations).", {DEFAULT_PROFILE: RRTPlanner}),
    PlannerSpec("rrt-star", "RRT*: parent choice and rewiring in a shrinking radius, anytime "
                "({n_iter} iterations per leg).",
                {DEFAULT_PROFILE: RRTStarPlanner,
                 "n2000": lambda: RRTStarPlanner(RRTStarParams(n_iter=2000))}),
    PlannerSpec("mmd-rrt", "MMD-RRT: multi-mode sampling with obstacle-density-adaptive steps "
                "(2D adaptation).", {DEFAULT_PROFILE: MMDRRTPlanner}),
    PlannerSpec("iapf", "IAPF: potential field with tangent-target local-minimum escape and "
                "adaptive steps (2D adaptation).", {DEFAULT_PROFILE: IAPFPlanner}),
    *[PlannerSpec(v.name, v.description, _mira_profiles(v.name, v.config)) for v in VARIANTS],
]

REGISTRY: dict[str, PlannerSpec] = {spec.name: spec for spec in _SPECS}
"""The built-in planners."""
_PLUGINS: dict[str, PlannerSpec] = {}
"""Plug-ins loaded in this process, by name."""


def algorithm_names() -> list[str]:
    """Registered algorithm names: built-ins in registry order, then loaded plug-ins."""
    return [*REGISTRY, *(n for n in _PLUGINS if n not in REGISTRY)]


def _class_spec(name: str, ref_kind: str, target: str, loaded, source: str) -> PlannerSpec:
    ref = PluginRef(ref_kind, target, class_version(loaded.cls))
    return PlannerSpec(name, loaded.description, loaded.profiles, plugin=ref,
                       source=f"{source} ({ref.version})")


def _command_spec(name: str, ref: PluginRef, cwd: Path) -> PlannerSpec:
    from mira.planners.command import CommandPlanner

    argv = ref.argv

    def make() -> Planner:
        return CommandPlanner(name, argv, cwd, honours_ceiling=bool(ref.honours_ceiling))

    return PlannerSpec(name, f"external program over JSON Lines: {' '.join(argv)}",
                       {DEFAULT_PROFILE: make}, plugin=ref,
                       source=f"command in {cwd} ({ref.version})")


def _entry_point_spec(name: str) -> PlannerSpec | None:
    ep = entry_points().get(name)
    if ep is None:
        return None
    return _class_spec(name, KIND_ENTRY_POINT, ep.value, load_entry_point(ep),
                       entry_point_source(ep))


def _check_plugin_name(name: str) -> None:
    if not isinstance(name, str) or not name.strip():
        raise InputError("a plug-in planner needs a name")
    if name in REGISTRY:
        raise InputError(f"'{name}' is a built-in algorithm: give the plug-in another name")


def register_plugin(name: str, *, entry: str | None = None,
                    command: list[str] | None = None, honours_ceiling: bool = False,
                    base_dir: Path | str = ".") -> PlannerSpec:
    """Load a plug-in (a `module:Class` entry, importable from `base_dir` too, or a command run
    in `base_dir`) and register it under `name` in this process; InputError saying why not."""
    _check_plugin_name(name)
    if (entry is None) == (command is None):
        raise InputError(f"plug-in '{name}': give exactly one of entry (module:Class) and "
                         "command")
    base = Path(base_dir).resolve()
    if entry is not None:
        spec = _class_spec(name, KIND_ENTRY, entry, load_class(entry, base), f"{entry}")
    else:
        spec = _command_spec(name, command_ref(command, base, honours_ceiling), base)
    _PLUGINS[name] = spec
    return spec


def activate_plugin(name: str, token: str, base_dir: Path | str = ".") -> PlannerSpec:
    """Make the plug-in a run key names available in this process (a worker's first run of
    it), refusing one whose code changed since its manifest was frozen (a new version)."""
    spec = _PLUGINS.get(name)
    if spec is not None and spec.plugin is not None and spec.plugin.token == token:
        return spec
    _check_plugin_name(name)
    ref = PluginRef.from_token(token)
    if ref.kind == KIND_ENTRY:
        spec = register_plugin(name, entry=ref.target, base_dir=base_dir)
    elif ref.kind == KIND_COMMAND:
        spec = register_plugin(name, command=ref.argv, honours_ceiling=bool(ref.honours_ceiling),
                               base_dir=base_dir)
    elif ref.kind == KIND_ENTRY_POINT:
        spec = _entry_point_spec(name)
        if spec is None or spec.plugin is None or spec.plugin.target != ref.target:
            raise InputError(f"algorithm '{name}': no installed entry point {ref.target} in "
                             f"group mira.planners (is its package installed?)")
        _PLUGINS[name] = spec
    else:
        raise InputError(f"algorithm '{name}': unknown plug-in kind '{ref.kind}'")
    if spec.plugin.version != ref.version:
        raise InputError(f"algorithm '{name}': the plug-in is now {spec.plugin.version} but its "
                         f"runs were frozen with {ref.version}; freeze the experiment again "
                         "(`mira freeze EXP`) so the new version gets its own run keys")
    return spec


def get_spec(name: str) -> PlannerSpec:
    """Look up an algorithm (built-in, loaded plug-in, or installed entry point); InputError
    listing the choices when unknown."""
    spec = REGISTRY.get(name) or _PLUGINS.get(name)
    if spec is not None:
        return spec
    spec = _entry_point_spec(name) if isinstance(name, str) else None
    if spec is not None:
        _PLUGINS[name] = spec
        return spec
    choices = [*algorithm_names(), *(n for n in entry_points() if n not in _PLUGINS)]
    raise InputError(f"unknown algorithm '{name}' (choose from: {', '.join(choices)}; or a "
                     "plug-in: module:Class, or a command)")


def resolve_planner(target: str | None, command: str | None = None,
                    base_dir: Path | str = ".") -> str:
    """The algorithm name a target runs under, registering a plug-in when it is one: a
    registered name, a `module:Class` / `file.py:Class` (importable from `base_dir` too), or an
    external program (`command`, run in `base_dir`); exactly one of target and command."""
    import shlex

    if target is None and command is None:
        raise InputError("name a planner: an algorithm, a module:Class, or --command PROGRAM")
    if target is not None and command is not None:
        raise InputError("give either an algorithm (or module:Class) or --command, not both")
    if command is not None:
        argv = shlex.split(command)
        if not argv:
            raise InputError("--command: must name a program, e.g. --command './my_planner'")
        name = Path(argv[0]).name
        register_plugin(name, command=argv, base_dir=base_dir)
        return name
    if is_entry_target(target):
        register_plugin(target, entry=target, base_dir=base_dir)
        return target
    get_spec(target)
    return target


def installed_plugins() -> dict[str, PlannerSpec | InputError]:
    """Every installed entry-point planner, loaded, or the error that loading it gave."""
    out: dict[str, PlannerSpec | InputError] = {}
    for name in sorted(entry_points()):
        try:
            out[name] = get_spec(name)
        except InputError as exc:
            out[name] = exc
    return out


def bound_ceiling(name: str, ceiling: int | None) -> int | None:
    """`PlannerSpec.bound_ceiling` by name; an unknown name keeps the ceiling (so a record of
    an algorithm no longer registered still says what it was run with)."""
    spec = REGISTRY.get(name) or _PLUGINS.get(name)
    return ceiling if spec is None else spec.bound_ceiling(ceiling)


def supports_updates(name: str) -> bool:
    """True when the algorithm accepts map updates between legs (the MIRA-PRM family)."""
    return get_spec(name).accepts_updates


def make_planner(name: str, profile: str | None = None,
                 overrides: dict | None = None) -> Planner:
    """A fresh planner instance for `name` (and profile, and parameter overrides)."""
    return get_spec(name).factory(profile, overrides)
