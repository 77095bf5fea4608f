"""`mira init DIR`: a study folder outside the repository, and the data a plain install ships.

The smoke pipelines (smoke, and smoke-movingai on the copied Moving AI maps) run inside the
folder with the default ./experiments, ./manifests and ./results; the template parses once its
map exists; a non-empty folder is refused unless --force, which only adds missing files; a
wheel built from a copy of the tree holds every definition, manifest and map dataset the
definitions read as data files under share/mira/ (pyproject.toml's data-files).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest
import yaml
from _cli import run

from mira.campaign.study import PLACEHOLDER_MAP, TEMPLATE_NAME, data_root
from mira.errors import InputError
from mira.pipeline import referenced_datasets

REPO = Path(__file__).resolve().parents[2]

COPY_IGNORE = shutil.ignore_patterns(".git", ".venv", "results", "build", "dist", "*.egg-info",
                                     "__pycache__", "*.pyc", "*.nbi", "*.nbc", ".pytest_cache",
                                     ".ruff_cache", ".hypothesis", ".import_linter_cache")


def _data_files() -> list[Path]:
    """Every file the study folder (and the wheel) must hold, relative to the repository."""
    out = sorted(Path("experiments") / p.name for p in (REPO / "experiments").glob("*.yaml"))
    out += [Path("experiments/README.md"), Path("manifests/README.md")]
    out += sorted(p.relative_to(REPO) for p in (REPO / "manifests").glob("*/*") if p.is_file())
    out += sorted(Path("examples") / p.name for p in (REPO / "examples").glob("*.py"))
    return out + _dataset_files()


DATASETS = [Path("data/maps/movingai")]
"""The map datasets the shipped definitions read (movingai.yaml, smoke-movingai.yaml)."""


def _dataset_files() -> list[Path]:
    """Every file of the datasets: maps, scenarios, README, SHA256SUMS."""
    return sorted(p.relative_to(REPO) for d in DATASETS for p in (REPO / d).rglob("*")
                  if p.is_file())


@pytest.fixture
def study(tmp_path, capsys):
    root = tmp_path / "study"
    code, out, err = run(["init", root], capsys)
    assert code == 0, err
    assert "initialised" in out
    return root


def test_init_copies_definitions_manifests_template_and_readme(study):
    assert data_root() == REPO                          # run from the checkout: its own files
    for rel in _data_files():
        assert (study / rel).read_bytes() == (REPO / rel).read_bytes(), rel
    assert (study / "experiments" / TEMPLATE_NAME).is_file()
    readme = " ".join((study / "README.md").read_text().split())  # as read, not as wrapped
    for cmd in ("mira run", "mira validate", "mira analyze", "movingai",
                "`data/maps/movingai/`: read by `movingai`, `movingai-scen`, `smoke-movingai`",
                "SHA256SUMS"):
        assert cmd in readme
    assert "copy or link" not in readme                  # the maps are there: nothing to do
    assert len(_dataset_files()) >= 60 and any(p.suffix == ".scen" for p in _dataset_files())
    from mira.cli.app import app

    has_report = any(c.name == "report" for c in app.registered_commands)
    assert ("mira report" in readme) == has_report


def test_smoke_runs_validates_and_analyses_inside_the_study(study, capsys, monkeypatch):
    monkeypatch.chdir(study)
    code, out, err = run(["run", "smoke", "--no-memory", "--jobs", "2"], capsys)
    assert code == 0, err
    assert "64 runs done" in out and "0 errors" in out
    assert len(list((study / "results" / "smoke" / "records").glob("part-*.parquet"))) >= 1
    code, out, err = run(["validate", "smoke"], capsys)
    assert code == 0, out + err
    assert "clean: manifest and results" in out
    code, out, err = run(["analyze", "smoke"], capsys)
    assert code == 0, err
    assert "table4_pairwise_effects" in out
    assert (study / "results" / "smoke" / "tables" / "table3_topology_success.md").is_file()
    code, brief, err = run(["analyze", "smoke", "--brief"], capsys)
    assert code == 0, err
    assert "table3_topology_success" in brief and "table4_pairwise_effects" in brief
    assert "resource_compliance" not in brief and "note: records used" not in brief
    assert "5 tables with their notes (3 more than shown)" in brief
    assert len(brief.splitlines()) < len(out.splitlines()) // 2
    from mira.cli.app import app

    if any(c.name == "report" for c in app.registered_commands):      # when it exists
        code, out, err = run(["report", "smoke", "--resamples", "200"], capsys)
        assert code == 0, err
        assert (study / "results" / "smoke" / "report.html").is_file()


def test_committed_manifests_validate_inside_the_study(study, capsys, monkeypatch):
    monkeypatch.chdir(study)
    for exp in ("exp9", "smoke-exp2", "smoke-exp5", "smoke-exp8"):
        code, out, err = run(["validate", exp], capsys)
        assert code == 0, out + err
    # the Moving AI definitions read the copied maps: their paths resolve, the content matches
    for exp in ("smoke-movingai", "movingai"):
        code, out, err = run(["validate", exp], capsys)
        assert code == 0 and "clean" in out, out + err
    code, out, err = run(["list"], capsys)
    assert code == 0, err
    unlisted = [line.split()[0] for line in out.splitlines() if "cannot be listed" in line]
    assert unlisted == ["my-study"]                         # only the template's placeholder


def test_smoke_movingai_runs_validates_and_analyses_inside_the_study(study, capsys,
                                                                     monkeypatch):
    monkeypatch.chdir(study)
    code, out, err = run(["run", "smoke-movingai", "--no-memory", "--jobs", "2"], capsys)
    assert code == 0, err
    assert "156 runs done" in out and "0 errors" in out
    code, out, err = run(["validate", "smoke-movingai"], capsys)
    assert code == 0 and "clean: manifest and results" in out, out + err
    code, out, err = run(["analyze", "smoke-movingai"], capsys)
    assert code == 0, err
    assert (study / "results" / "smoke-movingai" / "figures" / "success_vs_ceiling.png").is_file()


def test_referenced_datasets_and_a_missing_map_file(tmp_path):
    assert referenced_datasets(REPO) == {Path("data/maps/movingai"): [
        "movingai-scen", "movingai", "smoke-movingai"]}  # in the definitions' file order
    src = tmp_path / "src"
    (src / "experiments").mkdir(parents=True)
    (src / "experiments" / "mine.yaml").write_text(
        "maps:\n  files:\n    - ../data/maps/mine/a.map\n    - {path: ../maps/own.map}\n")
    with pytest.raises(InputError, match="mine.yaml: maps file ../data/maps/mine/a.map is not"):
        referenced_datasets(src)
    (src / "data" / "maps" / "mine" / "sub").mkdir(parents=True)
    for rel in ("a.map", "README.md", "sub/b.map"):
        (src / "data" / "maps" / "mine" / rel).write_text(rel)
    assert referenced_datasets(src) == {Path("data/maps/mine"): ["mine"]}


def test_template_parses_once_its_map_exists(study, capsys, monkeypatch):
    template = study / "experiments" / TEMPLATE_NAME
    doc = yaml.safe_load(template.read_text())
    assert doc["analysis"] == "exp9"
    assert [f["path"] for f in doc["maps"]["files"]] == [PLACEHOLDER_MAP]
    for key in ("title", "factor", "analysis", "protocol", "maps", "missions", "seeds",
                "conditions"):
        assert f"# {key}:" in template.read_text(), key        # a comment names each key
    monkeypatch.chdir(study)
    code, _, err = run(["freeze", "my-study"], capsys)
    assert code == 2 and "my-map.map" in err and "does not exist" in err
    code, out, err = run(["maps", "generate", "rooms", "--seed", "3", "--out",
                          "maps/my-map.map"], capsys)
    assert code == 0, err
    code, out, err = run(["freeze", "my-study"], capsys)
    assert code == 0, err
    assert "1 maps" in out and "48 run keys" in out
    code, out, err = run(["validate", "my-study"], capsys)
    assert code == 0, out + err


def test_refuses_a_non_empty_folder_and_force_adds_only_missing_files(tmp_path, capsys):
    root = tmp_path / "study"
    root.mkdir()
    (root / "notes.txt").write_text("mine")
    code, out, err = run(["init", root], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1 and "not empty" in err
    assert sorted(p.name for p in root.iterdir()) == ["notes.txt"]
    (root / "experiments").mkdir()
    (root / "experiments" / "exp9.yaml").write_text("# my own edit\n")
    (root / "README.md").write_text("my readme\n")
    code, out, err = run(["init", root, "--force"], capsys)
    assert code == 0, err
    assert "kept 2 existing" in out
    assert (root / "notes.txt").read_text() == "mine"
    assert (root / "experiments" / "exp9.yaml").read_text() == "# my own edit\n"
    assert (root / "README.md").read_text() == "my readme\n"
    assert (root / "experiments" / "smoke.yaml").is_file()
    assert (root / "manifests" / "exp9" / "manifest.yaml").is_file()
    assert (root / "data" / "maps" / "movingai" / "SHA256SUMS").is_file()
    mine = root / "data" / "maps" / "movingai" / "maze" / "maze-32-32-2.map"
    mine.write_text("my own copy\n")
    mine.parent.joinpath("maze-32-32-2-even-1.scen").unlink()
    code, out, err = run(["init", root, "--force"], capsys)            # adds the scen file only
    assert code == 0 and "wrote 1 files" in out, out
    assert mine.read_text() == "my own copy\n"
    assert mine.parent.joinpath("maze-32-32-2-even-1.scen").is_file()
    code, out, err = run(["init", root, "--force"], capsys)            # nothing left to add
    assert code == 0 and "wrote 0 files" in out
    file = tmp_path / "a-file"
    file.write_text("x")
    code, _, err = run(["init", file, "--force"], capsys)
    assert code == 2 and "is a file" in err


def test_pyproject_ships_every_manifest_folder():
    data = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"][
        "data-files"]
    for folder in sorted(p.name for p in (REPO / "manifests").iterdir() if p.is_dir()):
        assert data.get(f"share/mira/manifests/{folder}") == [f"manifests/{folder}/*"], folder


def test_pyproject_ships_every_dataset_folder():
    data = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"][
        "data-files"]
    assert sorted(referenced_datasets(REPO)) == DATASETS
    for dataset in DATASETS:
        top = sorted(p.relative_to(REPO).as_posix() for p in (REPO / dataset).iterdir()
                     if p.is_file())
        assert data.get(f"share/mira/{dataset.as_posix()}") == top, dataset
        for folder in sorted(p for p in (REPO / dataset).rglob("*") if p.is_dir()):
            rel = folder.relative_to(REPO).as_posix()
            assert data.get(f"share/mira/{rel}") == [f"{rel}/*"], rel
            assert not any(p.is_dir() for p in folder.iterdir()), rel  # one level: * suffices


def test_a_non_editable_install_ships_the_definitions_and_manifests(tmp_path):
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "PYTHONHOME", "PYTHONSTARTUP")}
    src = tmp_path / "src"                 # a copy: setuptools' build/ stays out of the tree
    shutil.copytree(REPO, src, ignore=COPY_IGNORE)
    dist = tmp_path / "dist"
    out = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w",
                          str(dist), str(src)], cwd=tmp_path, env=env, capture_output=True,
                         text=True, timeout=900, check=False)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    (wheel,) = dist.glob("mira-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    (data,) = {n.split("/")[0] for n in names if n.split("/")[0].endswith(".data")}
    for rel in _data_files():
        assert f"{data}/data/share/mira/{rel.as_posix()}" in names, rel
    assert "mira/campaign/study.py" in names and "mira/cli/init.py" in names
    assert not any(n.startswith("mira/experiments") or n.startswith("mira/manifests")
                   for n in names)                              # not copied into the package
    # installed, not editable, into a fresh venv (never into the running environment, whose
    # editable mira pip would uninstall): `mira init` finds the data under its share/mira
    prefix = tmp_path / "venv"
    for cmd in ([sys.executable, "-m", "venv", prefix],
                [prefix / "bin" / "python", "-m", "pip", "install", "--quiet", "--no-deps",
                 "--no-compile", wheel]):
        out = subprocess.run([str(c) for c in cmd], cwd=tmp_path, env=env, capture_output=True,
                             text=True, timeout=600, check=False)
        assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    (site,) = prefix.glob("lib/python*/site-packages")
    # run by this interpreter (it has the dependencies), the fresh venv's mira first on the path
    probe = ("import sys, mira; from mira.campaign.study import data_root; "
             "from mira.pipeline import init_study_folder; "
             "print(mira.__file__); print(data_root()); "
             "print(len(init_study_folder(sys.argv[1]).written))")
    out = subprocess.run([sys.executable, "-c", probe, str(tmp_path / "study")], cwd=tmp_path,
                         env={**env, "PYTHONPATH": str(site)}, capture_output=True, text=True,
                         timeout=300, check=False)
    assert out.returncode == 0, out.stderr[-3000:]
    module, root, written = out.stdout.splitlines()
    assert Path(module).is_relative_to(site)                          # the installed copy
    assert Path(root) == (prefix / "share" / "mira").resolve()
    assert int(written) == len(_data_files()) + 2                     # + template, README
    assert (tmp_path / "study" / "manifests" / "exp9" / "manifest.yaml").is_file()
    for rel in _dataset_files():                                      # the maps, byte for byte
        assert (tmp_path / "study" / rel).read_bytes() == (REPO / rel).read_bytes(), rel
