"""A study folder for a user outside this repository (`mira init DIR`): copies of the paper's
definitions and frozen manifests, a commented template for one's own maps and a README.

The definitions and manifests ship with the package as data files (`pyproject.toml`,
`[tool.setuptools.data-files]`): a plain `pip install .` puts them under
`<prefix>/share/mira/{experiments,manifests}/`. `data_root` finds them there (through the
installed distribution's file list, then the usual prefixes), or, when mira is imported from a
source checkout (an editable install, or the repository itself), in the checkout, which is
then the one source of truth. Only copies files: imports nothing from mira but the errors.
"""

from __future__ import annotations

import shutil
import sys
import sysconfig
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from mira.errors import InputError
from mira.util.folders import EXPERIMENTS_DIR, MANIFESTS_DIR

SHARE = Path("share") / "mira"
"""Where the data files install, relative to the installation prefix."""

TEMPLATE_NAME = "my-study.yaml"
PLACEHOLDER_MAP = "../maps/my-map.map"
"""The template's map path, relative to DIR/experiments/ (so DIR/maps/my-map.map)."""

NEEDS_SOURCE_MAPS = ("movingai", "movingai-scen", "smoke-movingai")
"""Definitions whose `files:` point at the Moving AI maps outside the study folder."""


def _is_data_root(path: Path) -> bool:
    return (path / "experiments" / "README.md").is_file() and (
        path / "manifests" / "README.md").is_file()


def _checkout() -> Path | None:
    """The source checkout mira is imported from (editable install or the repository)."""
    root = Path(__file__).resolve().parents[2]
    if (root / "pyproject.toml").is_file() and _is_data_root(root):
        return root
    return None


def _installed() -> Path | None:
    """<prefix>/share/mira of the installed distribution, when it holds the data files."""
    try:
        from importlib.metadata import PackageNotFoundError, distribution

        files = distribution("mira").files or []
    except PackageNotFoundError:
        files = []
    for f in files:
        parts = Path(str(f)).parts
        if parts[-3:] == ("mira", "experiments", "README.md") and "share" in parts:
            root = Path(str(f.locate())).resolve().parents[1]
            if _is_data_root(root):
                return root
    prefixes = [sys.prefix, sys.base_prefix, sysconfig.get_path("data")]
    try:
        import site

        prefixes.append(site.getuserbase())
    except (ImportError, AttributeError):
        pass
    for prefix in prefixes:
        if prefix and _is_data_root(Path(prefix) / SHARE):
            return Path(prefix) / SHARE
    return None


def data_root() -> Path:
    """The folder holding the paper's experiments/ and manifests/ (see the module doc)."""
    root = _checkout() or _installed()
    if root is None:
        raise InputError("the paper's definitions and manifests are not installed (no "
                         f"{SHARE}/experiments under {sys.prefix}, and mira is not imported "
                         "from a source checkout): reinstall with `pip install .`")
    return root


TEMPLATE = f"""\
# A study of your own on your own maps, run with the paper's Exp.9 protocol.
# Edit the map path(s) under `maps: files:`, then, from this study folder:
#   mira run my-study      (freezes manifests/my-study/ first, then runs every key)
#   mira validate my-study
#   mira analyze my-study
# The schema of every key: experiments/README.md.

# title: one line, shown by `mira list` (required)
title: "My study: the Exp.9 protocol on my own maps"
# factor: the varied factor, in words; its levels are the `conditions` (required)
factor: algorithm (ceiling 120)
# notes: free text (optional)
notes: >
  Replace the placeholder map path below with your own map files.
# analysis: which analysis `mira analyze` applies (exp1 ... exp9, movingai); exp9 gives
# Table 3 (success by family), Table 4 (pairwise effects) and the paper-vs-ours table
analysis: exp9
# protocol: the per-run deadline in seconds, the PAR-2 factor and the bootstrap replicates
protocol:
  deadline_s: 60
  par_factor: 2
  resamples: 20000
# maps: `files:` is a list of map files, paths relative to THIS file (so ../maps/ is the
# study folder's maps/), any supported format (.map, .npy, ROS .yaml, .png, .pgm);
# `id` defaults to the file stem, `family` is the label Table 3 stratifies by
maps:
  files:
    - {{path: {PLACEHOLDER_MAP}, family: my-family}}
    # - {{path: ../maps/another-map.map, id: another, family: my-family}}
# missions: the ordered sampling poses drawn on every map: mission patterns, targets per
# mission, missions per map and pattern, the first mission seed, the minimum clearance of a
# pose and the minimum distance between poses (cells)
missions:
  patterns: [cross-zone, distributed, clustered, random]
  n_targets: 6
  per_map: 1
  seed_base: 0
  clearance: 1.5
  min_separation: 6
# seeds: planner seeds per mission, a count S (0..S-1) or a list
seeds: 3
# conditions: the levels of the factor, each with a unique label, a resident-node ceiling
# and the algorithms it runs (`mira algorithms` lists them and their profiles)
conditions:
  - label: core
    node_ceiling: 120
    algorithms:
      - mira-prm
      - prm
      - prm-star
      - {{name: le-hg-prm, profile: frozen}}
"""


def readme_text(has_report: bool, data_section: str | None = None) -> str:
    """DIR/README.md: the three commands, and what needs the source maps (`data_section`:
    what `mira init` copied of them instead, when it did)."""
    report = ("mira report exp9                # one HTML page: results/exp9/report.html\n"
              if has_report else "")
    movingai = ", ".join(f"`{n}`" for n in NEEDS_SOURCE_MAPS)
    maps = data_section if data_section else f"""\
What needs the source maps: {movingai} read the 20 public Moving AI maps
through `files:` paths relative to `experiments/` (`../data/maps/movingai/...`, that is
a folder `data/maps/movingai/` inside this study folder). `mira run movingai` works without
them, from the committed manifest, which holds every map; `mira validate`, `mira analyze` and
`mira list` read the definitions and so need the maps at that path (copy or link the Moving AI
folder there). `mira list` also needs the map of `my-study.yaml`.
"""
    return f"""\
# A MIRA study folder

Made by `mira init`. `experiments/` holds the paper's campaign definitions (schema:
`experiments/README.md`) and `my-study.yaml`, a commented template for your own maps;
`manifests/` holds their frozen manifests (`manifests/README.md`); `mira run` writes
`results/`. Every command reads `./experiments`, `./manifests` and `./results` by default,
so run them from this folder:

```
mira run exp9 --jobs 2          # every run key of the frozen manifest; resumes when rerun
mira validate exp9              # the manifest and every record re-checked: exit 0 clean
mira analyze exp9               # tables in results/exp9/tables/, figures in results/exp9/figures/
{report}```

`mira run smoke` is the same protocol in miniature (64 run keys, seconds).

Your own maps: edit `experiments/my-study.yaml` (put your maps in `maps/` and fix the
`files:` paths), then `mira run my-study`, `mira validate my-study` and `mira analyze my-study`.
`mira run` freezes `manifests/my-study/` first.

{maps}"""


@dataclass
class Init:
    """What `mira init` did: the files written and the ones already there (kept)."""

    root: Path
    source: Path
    written: list[Path] = field(default_factory=list)
    kept: list[Path] = field(default_factory=list)


def _sources(source: Path) -> list[Path]:
    """Every file to copy, relative to `source`: experiments/*.yaml and README.md,
    manifests/README.md, every manifest folder's files and the example plug-ins
    (examples/*.py, which experiments/plugins.yaml names)."""
    out = [EXPERIMENTS_DIR / p.name for p in sorted((source / "experiments").glob("*.yaml"))]
    out += [Path("examples") / p.name for p in sorted((source / "examples").glob("*.py"))]
    out.append(EXPERIMENTS_DIR / "README.md")
    out.append(MANIFESTS_DIR / "README.md")
    for folder in sorted(p for p in (source / "manifests").iterdir() if p.is_dir()):
        out += [MANIFESTS_DIR / folder.name / f.name
                for f in sorted(folder.iterdir()) if f.is_file()]
    return out


def add_file(out: Init, rel: Path, write: Callable[[Path], object]) -> None:
    """Write `out.root / rel` through `write(temporary path)` and an atomic rename, unless it
    exists (then it is kept, never overwritten); note which in `out`."""
    dest = out.root / rel
    if dest.exists():
        out.kept.append(rel)
        return
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = dest.with_name(f".{dest.name}.tmp")
    write(tmp)
    tmp.replace(dest)
    out.written.append(rel)


def init_study(root: Path, *, force: bool = False, has_report: bool = False,
               source: Path | None = None) -> Init:
    """Create a study folder at `root`. InputError when it exists and is not empty (or is a
    file), unless `force`; with `force` only missing files are added, none is overwritten."""
    root = Path(root)
    if root.exists() and not root.is_dir():
        raise InputError(f"{root}: is a file, not a folder")
    if root.is_dir() and any(root.iterdir()) and not force:
        raise InputError(f"{root}: exists and is not empty (--force adds only the missing "
                         "files, overwriting none)")
    src = Path(source) if source is not None else data_root()
    out = Init(root=root, source=src)

    for rel in _sources(src):
        add_file(out, rel, lambda tmp, rel=rel: shutil.copyfile(src / rel, tmp))
    add_file(out, EXPERIMENTS_DIR / TEMPLATE_NAME, lambda tmp: tmp.write_text(TEMPLATE))
    add_file(out, Path("README.md"), lambda tmp: tmp.write_text(readme_text(has_report)))
    (root / "maps").mkdir(exist_ok=True)
    return out
