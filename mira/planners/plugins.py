"""Plug-in planners: a Python class named by `module:Class`, one an installed package registers
under the entry-point group `mira.planners`, or an external program spoken to over JSON Lines.

A plug-in's identity is a `PluginRef` (kind, target, version): its package's version, or the
SHA-256 of its source file or program, so two versions never share a run key. Loading a class
checks the contract's declared capabilities (`honours_ceiling`, `accepts_updates`); the
registry (`mira.planners.registry`) turns what is loaded here into a `PlannerSpec`.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.metadata as metadata
import importlib.util
import inspect
import json
import shutil
import sys
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from functools import lru_cache
from pathlib import Path

from mira.errors import InputError

ENTRY_POINT_GROUP = "mira.planners"
KIND_ENTRY = "entry"
"""A class named `module:Class` in a definition (`entry:`) or on the command line."""
KIND_ENTRY_POINT = "entry-point"
"""A class an installed package registers under ENTRY_POINT_GROUP."""
KIND_COMMAND = "command"
"""An external program speaking the JSON Lines protocol (docs/planner-protocol.md)."""


@dataclass(frozen=True)
class PluginRef:
    """What identifies a plug-in planner in a run key and a record."""

    kind: str
    target: str
    """`module:Class`, or the program's argv as JSON for a command."""
    version: str
    honours_ceiling: bool | None = None
    """For a command (a program cannot declare it itself): a node ceiling binds it."""

    @property
    def token(self) -> str:
        """Canonical JSON of the fields (RunSpec.plugin, the record's `plugin` column)."""
        doc = {k: v for k, v in asdict(self).items() if v is not None}
        return json.dumps(doc, sort_keys=True, separators=(",", ":"))

    @classmethod
    def from_token(cls, token: str) -> PluginRef:
        """The ref a token encodes; InputError for a token that is not one."""
        try:
            doc = json.loads(token)
            return cls(**doc)
        except (ValueError, TypeError) as exc:
            raise InputError(f"not a plug-in identity: {token!r} ({exc})") from None

    @property
    def argv(self) -> list[str]:
        """A command's argv."""
        return list(json.loads(self.target))

    @property
    def source(self) -> str:
        """Where the planner comes from, for `mira algorithms` and messages."""
        if self.kind == KIND_COMMAND:
            return f"command {' '.join(self.argv)} ({self.version})"
        return f"{self.kind} {self.target} ({self.version})"


@dataclass(frozen=True)
class LoadedClass:
    """A plug-in class with the profiles it offers (name -> constructor)."""

    cls: type
    profiles: dict[str, Callable[[], object]]
    description: str


def is_entry_target(text: str) -> bool:
    """True for a `module:Class` or `path/to/file.py:Class` reference."""
    mod, sep, attr = text.rpartition(":")
    if not (sep and mod and attr) or not all(p.isidentifier() for p in attr.split(".")):
        return False
    return mod.endswith(".py") or all(p.isidentifier() for p in mod.split("."))


def _import_file(path: Path, target: str) -> object:
    """A module loaded from a `.py` file, under a name unique to the file's path."""
    if not path.is_file():
        raise InputError(f"'{target}': no such file {path}")
    digest = hashlib.sha256(str(path).encode()).hexdigest()[:12]
    name = f"mira_plugin_{path.stem}_{digest}"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    return module


def _on_path(base_dir: Path | None) -> None:
    """Make modules in `base_dir` (a definition's folder) importable."""
    if base_dir is not None:
        folder = str(Path(base_dir).resolve())
        if folder not in sys.path:
            sys.path.insert(0, folder)


def import_target(target: str, base_dir: Path | None = None) -> type:
    """The class `module:Class` (or `file.py:Class`, relative to `base_dir`) names; InputError
    saying what could not be imported."""
    if not is_entry_target(target):
        raise InputError(f"'{target}': expected module:Class or path/to/file.py:Class, e.g. "
                         "mypkg.planners:MyPlanner")
    mod_name, _, attr = target.rpartition(":")
    _on_path(base_dir)
    try:
        if mod_name.endswith(".py"):
            obj: object = _import_file((Path(base_dir or ".") / mod_name).resolve(), target)
        else:
            obj = importlib.import_module(mod_name)
    except ImportError as exc:
        raise InputError(f"'{target}': cannot import module '{mod_name}': {exc}") from None
    except Exception as exc:  # noqa: BLE001 - a plug-in module that fails while importing
        raise InputError(f"'{target}': importing module '{mod_name}' raised "
                         f"{type(exc).__name__}: {exc}") from None
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise InputError(f"'{target}': module '{mod_name}' has no attribute '{attr}'")
        obj = getattr(obj, part)
    if not inspect.isclass(obj):
        raise InputError(f"'{target}': '{attr}' is not a class")
    return obj


def check_class(cls: type, target: str) -> None:
    """InputError unless `cls` follows the planner contract's declared parts."""
    if not callable(getattr(cls, "plan_mission", None)):
        raise InputError(f"'{target}': a planner class needs a plan_mission(grid, poses, rng, "
                         "budget, deadline, updates) method (see mira/planners/base.py)")
    for flag in ("honours_ceiling", "accepts_updates"):
        if not isinstance(getattr(cls, flag, None), bool):
            raise InputError(f"'{target}': a planner class must declare `{flag}` as a bool "
                             "class attribute (does a node ceiling bind it / does it take map "
                             "updates?)")


def load_class(target: str, base_dir: Path | None = None) -> LoadedClass:
    """Import and check a plug-in class; its profiles are `default` (no arguments) plus the
    `profiles` class attribute, a mapping profile -> constructor keyword arguments."""
    from mira.util.protocol import DEFAULT_PROFILE

    cls = import_target(target, base_dir)
    check_class(cls, target)
    extra = getattr(cls, "profiles", None) or {}
    if not isinstance(extra, dict) or not all(isinstance(v, dict) for v in extra.values()):
        raise InputError(f"'{target}': `profiles` must map a profile name to constructor "
                         "keyword arguments")
    profiles: dict[str, Callable[[], object]] = {DEFAULT_PROFILE: cls}
    for name, kwargs in extra.items():
        profiles[str(name)] = (lambda kw=dict(kwargs): cls(**kw))
    doc = (getattr(cls, "description", None) or inspect.getdoc(cls) or "").strip()
    return LoadedClass(cls, profiles, doc.splitlines()[0] if doc else f"plug-in {target}")


@lru_cache(maxsize=1)
def _distributions() -> dict[str, list[str]]:
    return dict(metadata.packages_distributions())


def _sha256_file(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def class_version(cls: type) -> str:
    """A plug-in class's version: its distribution's version when its top-level package is
    installed as one, else the SHA-256 of its module's file; plus `plugin_version` if the class
    declares one (e.g. the version of the library it wraps)."""
    top = cls.__module__.split(".")[0]
    dists = _distributions().get(top)
    if dists:
        version = f"{dists[0]} {metadata.version(dists[0])}"
    else:
        module = sys.modules.get(cls.__module__)
        path = getattr(module, "__file__", None)
        version = f"sha256:{_sha256_file(Path(path))}" if path else "unversioned"
    extra = getattr(cls, "plugin_version", None)
    return f"{version}; {extra}" if isinstance(extra, str) and extra else version


def entry_points() -> dict[str, metadata.EntryPoint]:
    """The installed planners of ENTRY_POINT_GROUP, by name (not imported yet)."""
    return {ep.name: ep for ep in metadata.entry_points(group=ENTRY_POINT_GROUP)}


def entry_point_source(ep: metadata.EntryPoint) -> str:
    """`entry point of DIST` for `mira algorithms`."""
    dist = getattr(ep, "dist", None)
    return f"entry point of {dist.name} {dist.version}" if dist is not None else "entry point"


def load_entry_point(ep: metadata.EntryPoint) -> LoadedClass:
    """Import an entry point's class (InputError naming the entry point when that fails)."""
    try:
        return load_class(ep.value)
    except InputError as exc:
        raise InputError(f"algorithm '{ep.name}' ({entry_point_source(ep)}): {exc}") from None


def program_path(argv: Sequence[str], cwd: Path) -> Path | None:
    """The executable argv[0] names, relative to `cwd` or on PATH (None when not found)."""
    first = Path(argv[0])
    if first.parent != Path("."):
        path = first if first.is_absolute() else Path(cwd) / first
        return path if path.is_file() else None
    found = shutil.which(argv[0])
    return Path(found) if found else None


def command_version(argv: Sequence[str], cwd: Path) -> str:
    """A command's version: the SHA-256 of its program and of every argument that names a file
    (relative to `cwd`), so editing the program or its script gives new run keys."""
    digest = hashlib.sha256()
    program = program_path(argv, cwd)
    if program is None:
        raise InputError(f"command {' '.join(argv)}: program '{argv[0]}' not found (relative to "
                         f"{cwd} or on PATH)")
    files = [program] + [Path(cwd) / a for a in argv[1:] if (Path(cwd) / a).is_file()]
    for path in files:
        digest.update(_sha256_file(path).encode())
    return f"sha256:{digest.hexdigest()}"


def command_ref(argv: Sequence[str], cwd: Path, honours_ceiling: bool = False) -> PluginRef:
    """The identity of an external program (InputError when argv is empty or not found)."""
    argv = [str(a) for a in argv]
    if not argv or not argv[0]:
        raise InputError("command: must name a program, e.g. [\"./my_planner\", \"--flag\"]")
    return PluginRef(KIND_COMMAND, json.dumps(argv, separators=(",", ":")),
                     command_version(argv, cwd), bool(honours_ceiling))
