"""Show that a refactoring changed no behaviour: same records, same frozen manifests.

    python benchmarks/same_behaviour.py [--base REV] [--campaigns smoke,smoke-exp2,...]

What it does:

1. Checks REV (default 54c2bc7, the last commit before the package restructuring) out into a
   temporary `git worktree` (`git worktree add --detach`), removed at the end even on error.
2. Runs the same small campaigns (default: smoke, smoke-exp2, smoke-exp5, smoke-exp8,
   smoke-movingai) with the base code and with the current code (the working tree holding this
   script), each side reading the definitions in its own experiments/ folder and writing into
   its own temporary manifests and results folders (`mira run EXP --jobs 1 --no-memory`).
3. Compares the two sides' records run key by run key and column by column, excluding the
   columns that vary by execution (TIMING_FIELDS and PROVENANCE_FIELDS of the *current* record
   schema) and the `*_time_s` entries inside `events`; floats must be equal exactly and lists
   element by element.
4. Re-freezes every committed manifest under manifests/ with the current code into a temporary
   folder (`mira freeze EXP --manifests-dir TMP`) and compares each file byte for byte.

It prints one line per campaign and per manifest and exits 0 when everything is the same, 1 on
any difference, and 2 when something could not be compared at all (setup failure, or a side's
`mira run` failed: e.g. the current tree does not import).

How the two trees are kept apart. The venv holds an editable install of the current checkout
(a setuptools `__editable__` finder mapping `mira` to it). That finder is *appended* to
`sys.meta_path`, so an entry on `sys.path` wins over it. Each side therefore runs in its own
subprocess (the venv's interpreter) whose working directory is its tree, with
`PYTHONPATH=<tree>` (inherited by any worker process) and a small bootstrap that puts the tree
first on `sys.path`, imports `mira`, and aborts (exit 3) unless `mira.__file__` lies in that
tree; at exit it checks again that every loaded `mira.*` module came from that tree. The CLI
entry of each revision is read from its own pyproject.toml (`[project.scripts] mira`:
`mira.cli:main` at 54c2bc7, `mira.cli.app:main` now). As a last check, every base record's
`git_commit` provenance must be the base commit (the package computes it from the checkout it
was imported from). The comparison itself imports the current tree only. The current side
is the live working tree: edits made while the script runs reach the later subprocesses.

Where the worktree sits. Definitions name map files relative to themselves (smoke-movingai
reads `../data/maps/movingai/...` from experiments/, inside the checkout). The worktree is
created at `TMP/base` with its own `data/`; a base revision from before the maps moved into
the checkout (c479eed) cannot run smoke-movingai, which is then reported as not compared.
"""

from __future__ import annotations

import argparse
import importlib
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import tomllib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

CURRENT = Path(__file__).resolve().parents[1]
DEFAULT_BASE = "54c2bc7"
DEFAULT_CAMPAIGNS = ("smoke", "smoke-exp2", "smoke-exp5", "smoke-exp8", "smoke-movingai")
SUBPROCESS_TIMEOUT_S = 3600
MAX_SHOWN = 5
"""Differences printed in detail per campaign or manifest (all of them are counted)."""

BOOTSTRAP = r"""
import atexit, importlib, os, sys
from pathlib import Path
tree, entry, argv = Path(sys.argv[1]).resolve(), sys.argv[2], sys.argv[3:]
sys.path.insert(0, str(tree))

def _outside():
    bad = []
    for name, mod in list(sys.modules.items()):
        if name == "mira" or name.startswith("mira."):
            f = getattr(mod, "__file__", None)
            if f and not Path(f).resolve().is_relative_to(tree):
                bad.append(f"{name} from {f}")
    return bad

def _check(when):
    bad = _outside()
    if bad:
        sys.stderr.write(f"same_behaviour: {when}: mira modules not from {tree}: {bad[:5]}\n")
        sys.stderr.flush()
        os._exit(3)

import mira
_check("after import")
atexit.register(_check, "at exit")
module, _, func = entry.partition(":")
main = getattr(importlib.import_module(module), func)
_check("after loading the CLI entry")
sys.argv = ["mira", *argv]
main(argv)
"""
"""Run one `mira` command from the tree given as argv[1] (entry point as argv[2])."""


class SetupError(RuntimeError):
    """A side could not be prepared or run (not a behaviour difference)."""


@dataclass
class Side:
    """One tree to run: its label, checkout root, CLI entry and output folders."""

    label: str
    tree: Path
    entry: str
    out: Path

    @property
    def blind_provenance(self) -> bool:
        """This tree's provenance cannot see its own checkout (mira/util/provenance.py before
        the 2026-12-21 fix looked for it at mira/), so its records carry no git_commit."""
        path = self.tree / "mira" / "util" / "provenance.py"
        return path.is_file() and "Path(__file__).resolve().parent.parent)" in path.read_text()

    @property
    def manifests(self) -> Path:
        """This side's temporary manifests folder."""
        return self.out / "manifests"

    @property
    def results(self) -> Path:
        """This side's temporary results folder."""
        return self.out / "results"


@dataclass
class Comparison:
    """Outcome of comparing one campaign's records."""

    keys: int = 0
    columns: int = 0
    differences: int = 0
    details: list[str] = field(default_factory=list)

    def add(self, message: str) -> None:
        """Count one difference and keep its message if few are shown so far."""
        self.differences += 1
        if len(self.details) < MAX_SHOWN:
            self.details.append(message)


def git(*args: str, cwd: Path = CURRENT) -> str:
    """Output of a git command in the current checkout (raises SetupError on failure)."""
    out = subprocess.run(["git", "-C", str(cwd), *args], capture_output=True, text=True,
                         check=False)
    if out.returncode != 0:
        raise SetupError(f"git {' '.join(args)}: {out.stderr.strip()}")
    return out.stdout.strip()


def cli_entry(tree: Path) -> str:
    """The `mira` console entry ('module:function') declared by a tree's pyproject.toml."""
    doc = tomllib.loads((tree / "pyproject.toml").read_text())
    try:
        return doc["project"]["scripts"]["mira"]
    except KeyError:
        raise SetupError(f"{tree}/pyproject.toml declares no [project.scripts] mira") from None


def mira(side: Side, args: Sequence[str], log: Path) -> None:
    """Run `mira ARGS` with a side's code in a subprocess; raise SetupError when it fails."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    env.update(PYTHONPATH=str(side.tree), PYTHONNOUSERSITE="1")
    cmd = [sys.executable, "-c", BOOTSTRAP, str(side.tree), side.entry, *args]
    with log.open("w") as fh:
        proc = subprocess.run(cmd, cwd=side.tree, env=env, stdout=fh, stderr=subprocess.STDOUT,
                              timeout=SUBPROCESS_TIMEOUT_S, check=False)
    if proc.returncode != 0:
        tail = "\n".join(log.read_text(errors="replace").splitlines()[-15:])
        raise SetupError(f"{side.label}: mira {' '.join(args)} exited {proc.returncode} "
                         f"(log {log}):\n{tail}")


def current_rules() -> tuple[frozenset[str], Callable[[str], str]]:
    """Excluded columns and the events-time stripper, from the current tree's code."""
    sys.path.insert(0, str(CURRENT))
    try:
        import mira as current_mira
    except Exception as exc:  # a tree mid-edit can fail in any way
        raise SetupError(f"the current tree does not import: {exc!r}") from exc
    if not Path(current_mira.__file__).resolve().is_relative_to(CURRENT):
        raise SetupError(f"comparison imported mira from {current_mira.__file__}, not {CURRENT}")
    schema = None
    for name in ("mira.records.schema", "mira.records"):
        try:
            schema = importlib.import_module(name)
        except ImportError:
            continue
        if hasattr(schema, "TIMING_FIELDS"):
            break
    if schema is None or not hasattr(schema, "TIMING_FIELDS"):
        raise SetupError("the current code has no TIMING_FIELDS (mira.records.schema)")
    try:
        strip = importlib.import_module("mira.records.build").strip_event_times
    except (ImportError, AttributeError):
        raise SetupError("the current code has no mira.records.build.strip_event_times") from None
    return frozenset(schema.TIMING_FIELDS) | frozenset(schema.PROVENANCE_FIELDS), strip


def read_records(results: Path, campaign: str) -> tuple[dict[str, dict], dict[str, str], int]:
    """Records by run key, column types, and the number of rows (duplicates included)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    files = sorted((results / campaign).rglob("part-*.parquet"))
    if not files:
        raise SetupError(f"no record part files under {results / campaign}")
    table = pa.concat_tables([pq.read_table(f) for f in files], promote_options="default")
    types = {f.name: str(f.type) for f in table.schema}
    rows = table.to_pylist()
    return {r["run_key"]: r for r in rows}, types, len(rows)


def same(a: object, b: object) -> bool:
    """Exact equality: floats bit-for-bit equal in value (NaN equals NaN), lists element-wise."""
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    return type(a) is type(b) and a == b


def short(value: object, width: int = 70) -> str:
    """A value's repr cut to `width` characters."""
    text = repr(value)
    return text if len(text) <= width else text[: width - 3] + "..."


def first_mismatch(a: object, b: object, where: str = "") -> str:
    """Where two values first differ (an index path into nested lists) and the two values."""
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return f"{where} length {len(a)} vs {len(b)}"
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            if not same(x, y):
                return first_mismatch(x, y, f"{where}[{i}]")
    return f"{where} base={short(a)} current={short(b)}".strip()


def compare_records(base: Side, current: Side, campaign: str, excluded: frozenset[str],
                    strip: Callable[[str], str], base_commit: str) -> Comparison:
    """Compare one campaign's records of both sides, run key by run key, column by column."""
    out = Comparison()
    a, a_types, a_rows = read_records(base.results, campaign)
    b, b_types, b_rows = read_records(current.results, campaign)
    for label, recs, rows in (("base", a, a_rows), ("current", b, b_rows)):
        if rows != len(recs):
            out.add(f"{label}: {rows - len(recs)} duplicate run keys")
    wrong = {r.get("git_commit") for r in a.values()} - {base_commit}
    if wrong == {None} and base.blind_provenance:
        print(f"note: {campaign}: the base records carry no git_commit (the base revision's "
              "provenance looked for its checkout one folder too deep, fixed on 2026-12-21); "
              "the bootstrap's check that every mira module came from the base tree stands")
        wrong = set()
    if wrong:
        raise SetupError(f"{campaign}: base records carry git_commit {sorted(map(str, wrong))}, "
                         f"not the base commit {base_commit}: the base code did not run")
    from mira.records.schema import LEGACY_NAMES

    renamed = {old: new for old, new in LEGACY_NAMES.items() if old in a_types}
    if renamed:  # a column the current schema reads under its new name
        a_types = {renamed.get(c, c): v for c, v in a_types.items()}
        a = {k: {renamed.get(c, c): v for c, v in r.items()} for k, r in a.items()}
    for key in sorted(a.keys() - b.keys()):
        out.add(f"run key {key} only in base")
    for key in sorted(b.keys() - a.keys()):
        out.add(f"run key {key} only in current")
    columns = [c for c in a_types if c in b_types and c not in excluded]
    for c in a_types:
        if c not in b_types and c not in excluded:
            out.add(f"column {c} only in base")
    added = [c for c in b_types if c not in a_types and c not in excluded]
    if added:  # new columns: nothing in the base to compare them with
        print(f"note: {campaign}: column(s) new in the current schema, not compared: "
              f"{', '.join(added)}")
    for c in columns:
        if a_types[c] != b_types[c]:
            out.add(f"column {c}: type {a_types[c]} vs {b_types[c]}")
    keys = sorted(a.keys() & b.keys())
    out.keys, out.columns = len(keys), len(columns)
    for key in keys:
        ra, rb = a[key], b[key]
        for c in columns:
            x, y = ra[c], rb[c]
            if c == "events" and isinstance(x, str) and isinstance(y, str):
                x, y = strip(x), strip(y)
            if not same(x, y):
                out.add(f"run key {key} ({ra.get('algorithm')}) {c}: {first_mismatch(x, y)}")
    return out


def compare_folders(committed: Path, fresh: Path) -> list[str]:
    """Files that differ (or exist on one side only) between two manifest folders."""
    names_a = {p.relative_to(committed) for p in committed.rglob("*") if p.is_file()}
    names_b = {p.relative_to(fresh) for p in fresh.rglob("*") if p.is_file()}
    problems = [f"{n} only in the committed folder" for n in sorted(names_a - names_b)]
    problems += [f"{n} only in the re-frozen folder" for n in sorted(names_b - names_a)]
    problems += [f"{n} differs" for n in sorted(names_a & names_b)
                 if (committed / n).read_bytes() != (fresh / n).read_bytes()]
    return problems


def check_manifests(current: Side, frozen: Path, logs: Path) -> int:
    """Re-freeze each committed manifest with the current code; print a line each; count diffs."""
    committed = sorted(p.parent for p in (CURRENT / "manifests").glob("*/manifest.yaml"))
    if not committed:
        print("manifests: none committed under manifests/", flush=True)
        return 0
    bad = 0
    for folder in committed:
        name = folder.name
        try:
            mira(current, ["freeze", name, "--experiments-dir", "experiments",
                           "--manifests-dir", str(frozen)], logs / f"freeze-{name}.log")
        except SetupError as exc:
            print(f"manifest {name:16s} NOT RE-FROZEN: {exc}", flush=True)
            bad += 1
            continue
        problems = compare_folders(folder, frozen / name)
        n_files = sum(1 for p in folder.rglob("*") if p.is_file())
        if problems:
            bad += 1
            shown = "; ".join(problems[:MAX_SHOWN])
            print(f"manifest {name:16s} DIFFERENT ({len(problems)} of {n_files} files): {shown}",
                  flush=True)
        else:
            print(f"manifest {name:16s} identical ({n_files} files, byte for byte)", flush=True)
    return bad


def make_worktree(rev: str, tmp: Path) -> tuple[Path, str]:
    """Check REV out at TMP/base; return (tree, full commit)."""
    commit = git("rev-parse", "--verify", f"{rev}^{{commit}}")
    tree = tmp / "base"
    git("worktree", "add", "--detach", str(tree), commit)
    return tree, commit


def remove_worktree(tree: Path) -> None:
    """Remove the temporary worktree and its registration (best effort, never raises)."""
    try:
        git("worktree", "remove", "--force", str(tree))
    except SetupError as exc:
        print(f"warning: {exc}; removing the folder and pruning", file=sys.stderr)
        shutil.rmtree(tree, ignore_errors=True)
        subprocess.run(["git", "-C", str(CURRENT), "worktree", "prune"], check=False)


def run_all(rev: str, campaigns: Sequence[str], tmp: Path, manifests: bool) -> int:
    """Everything inside the temporary folder; returns the exit code."""
    logs = tmp / "logs"
    logs.mkdir()
    excluded, strip = current_rules()
    tree, commit = make_worktree(rev, tmp)
    try:
        base = Side("base", tree, cli_entry(tree), tmp / "out-base")
        current = Side("current", CURRENT, cli_entry(CURRENT), tmp / "out-current")
        print(f"base    {commit[:12]} at {tree} (entry {base.entry})")
        print(f"current working tree {CURRENT} (HEAD {git('rev-parse', '--short', 'HEAD')}, "
              f"entry {current.entry})")
        print(f"excluded columns: {', '.join(sorted(excluded))}; events without *_time_s",
              flush=True)
        for side in (base, current):
            side.out.mkdir()
            mira(side, ["--version"], logs / f"{side.label}-preflight.log")
        bad = failed = 0
        for name in campaigns:
            try:
                for side in (base, current):
                    mira(side, ["run", name, "--jobs", "1", "--no-memory",
                                "--experiments-dir", "experiments",
                                "--manifests-dir", str(side.manifests),
                                "--results-dir", str(side.results)],
                         logs / f"{side.label}-run-{name}.log")
                result = compare_records(base, current, name, excluded, strip, commit)
            except SetupError as exc:
                print(f"campaign {name:16s} NOT COMPARED: {exc}", flush=True)
                failed += 1
                continue
            frozen = compare_folders(base.manifests / name, current.manifests / name)
            verdict = "same" if not frozen else f"DIFFERENT ({'; '.join(frozen)})"
            print(f"campaign {name:16s} {result.keys:4d} keys compared, {result.columns:3d} "
                  f"columns compared, {result.differences} differences; "
                  f"both sides' frozen manifests {verdict}", flush=True)
            for line in result.details:
                print(f"    {line}")
            if result.differences > MAX_SHOWN:
                print(f"    ... and {result.differences - MAX_SHOWN} more")
            bad += result.differences + len(frozen)
        if manifests:
            bad += check_manifests(current, tmp / "frozen", logs)
        return 2 if failed else 1 if bad else 0
    finally:
        remove_worktree(tree)


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    """Command-line options."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--base", default=DEFAULT_BASE,
                   help=f"revision to compare against (default {DEFAULT_BASE})")
    p.add_argument("--campaigns", default=",".join(DEFAULT_CAMPAIGNS),
                   help="comma-separated experiment definitions to run on both sides")
    p.add_argument("--no-manifests", dest="manifests", action="store_false",
                   help="skip re-freezing the committed manifests")
    p.add_argument("--keep", action="store_true",
                   help="keep the temporary results, manifests and logs (the worktree goes)")
    return p.parse_args(argv)


def _terminate(signum: int, _frame: object) -> None:
    """Turn SIGTERM into SystemExit so the worktree is still removed."""
    raise SystemExit(128 + signum)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: prepare the temporary folder, run, clean up, return the exit code."""
    args = parse_args(argv)
    campaigns = [c.strip() for c in args.campaigns.split(",") if c.strip()]
    signal.signal(signal.SIGTERM, _terminate)
    tmp = Path(tempfile.mkdtemp(prefix="mira-same-behaviour-")).resolve()
    try:
        return run_all(args.base, campaigns, tmp, args.manifests)
    except SetupError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    finally:
        if args.keep:
            print(f"kept {tmp}", file=sys.stderr)
        else:
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
