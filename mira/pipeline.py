"""Where a campaign lives on disk and the steps that tie definitions, manifests and results.

experiments/<exp>.yaml  ->  manifests/<exp>/ (frozen)  ->  results/<exp>/records/part-*.parquet
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mira.campaign.definition import experiment_path, load_definition
from mira.campaign.expand import load_design
from mira.campaign.manifest import (
    ERROR,
    MANIFEST_FILE,
    Manifest,
    Problem,
    check_manifest,
    freeze,
    load_manifest,
)
from mira.util.folders import EXPERIMENTS_DIR, MANIFESTS_DIR, RESULTS_DIR


def manifest_dir(experiment: str, manifests_dir: Path = MANIFESTS_DIR) -> Path:
    """The manifest folder of an experiment (by its definition's name)."""
    return Path(manifests_dir) / Path(experiment).stem


def freeze_experiment(experiment: str, experiments_dir: Path = EXPERIMENTS_DIR,
                      manifests_dir: Path = MANIFESTS_DIR) -> Path:
    """Expand a definition and freeze it into manifests/<exp>/ (deterministic)."""
    path = experiment_path(experiment, experiments_dir)
    design = load_design(str(path), experiments_dir)
    return freeze(design, manifest_dir(design.experiment, manifests_dir), source_dir=path.parent)


def ensure_manifest(experiment: str, experiments_dir: Path = EXPERIMENTS_DIR,
                    manifests_dir: Path = MANIFESTS_DIR) -> Manifest:
    """Load the frozen manifest, freezing it first when it does not exist yet."""
    path = experiment_path(experiment, experiments_dir)
    directory = manifest_dir(path.stem, manifests_dir)
    if not (directory / MANIFEST_FILE).exists():
        freeze_experiment(str(path), experiments_dir, manifests_dir)
    return load_manifest(directory)


@dataclass
class Validation:
    """What `mira validate` found: manifest and results problems, errors and warnings."""

    manifest_problems: list[Problem] = field(default_factory=list)
    result_problems: list[str] = field(default_factory=list)
    results_checked: bool = False

    @property
    def errors(self) -> list[str]:
        """Every error-level finding as a message."""
        return ([p.message for p in self.manifest_problems if p.severity == ERROR]
                + list(self.result_problems))

    @property
    def warnings(self) -> list[str]:
        """Warnings (they do not fail validation)."""
        return [p.message for p in self.manifest_problems if p.severity != ERROR]


def validate_experiment(experiment: str, experiments_dir: Path = EXPERIMENTS_DIR,
                        manifests_dir: Path = MANIFESTS_DIR,
                        results_dir: Path = RESULTS_DIR, *, deep: bool = False) -> Validation:
    """Check the frozen manifest against its definition, then the results when there are any.

    `deep` also rebuilds every map and mission from its spec and compares the content
    (`deep_problems`), and re-validates every record, not only the `ok` ones (`check_results`).
    InputError when `results_dir` exists but is not a directory.
    """
    from mira.campaign.manifest import deep_problems
    from mira.errors import InputError
    from mira.records.schema import records_dir
    from mira.run.results_check import check_results

    if Path(results_dir).exists() and not Path(results_dir).is_dir():
        raise InputError(f"--results-dir {results_dir}: is a file, not a folder")
    path = experiment_path(experiment, experiments_dir)
    design = load_design(str(path), experiments_dir)
    directory = manifest_dir(design.experiment, manifests_dir)
    out = Validation(manifest_problems=check_manifest(directory, design))
    if any(p.severity == ERROR for p in out.manifest_problems):
        return out
    manifest = load_manifest(directory)
    if deep:
        out.manifest_problems += deep_problems(manifest, path.parent)
    if records_dir(Path(results_dir), design.experiment).exists() or (
            Path(results_dir) / design.experiment).is_file():
        out.results_checked = True
        out.result_problems = check_results(manifest, Path(results_dir), deep=deep)
    return out


def analyze_experiment(experiment: str, experiments_dir: Path = EXPERIMENTS_DIR,
                       manifests_dir: Path = MANIFESTS_DIR, results_dir: Path = RESULTS_DIR, *,
                       resamples: int | None = None, seed: int = 0,
                       allow_incomplete: bool = False, report: Path | None = None):
    """Analyse the records of a frozen experiment into results/<exp>/{tables,figures}, then
    write its HTML report (`report`, default results/<exp>/report.html; see `write_report`).

    Refuses (InputError) when a part file is unreadable or foreign (naming it and
    `mira repair`), or when `mira validate` would report problems, unless `allow_incomplete`,
    in which case missing records are allowed and every table says so.
    """
    from mira.analysis.analyze import analyze
    from mira.campaign.definition import load_definition
    from mira.errors import InputError
    from mira.records.parts import read_usable_records
    from mira.records.schema import records_dir

    path = experiment_path(experiment, experiments_dir)
    definition = load_definition(str(path), experiments_dir)
    kind = definition.analysis or path.stem
    directory = manifest_dir(path.stem, manifests_dir)
    manifest = load_manifest(directory)
    table = read_usable_records(Path(results_dir), manifest.experiment)  # read once, used below
    rdir = records_dir(Path(results_dir), manifest.experiment)
    if not rdir.exists():
        raise InputError(f"no records for {manifest.experiment} in {rdir}: run "
                         f"`mira run {manifest.experiment}` first")
    v = validate_experiment(str(path), experiments_dir, manifests_dir, results_dir)
    blocking = [m for m in v.errors if not (allow_incomplete and "missing" in m)]
    if blocking:
        raise InputError(f"{manifest.experiment}: `mira validate` finds {len(blocking)} "
                         f"problem(s), e.g. {blocking[0]}")
    records = table.to_pandas()
    result = analyze(kind, records, manifest.protocol,
                     Path(results_dir) / manifest.experiment, resamples=resamples, seed=seed,
                     allow_incomplete=allow_incomplete, expected_keys=manifest.runs)
    out = Path(report) if report is not None else result.out_dir / REPORT_FILE
    write_report(out, result, v, records, experiment=manifest.experiment,
                 title=definition.title, factor=definition.factor, manifest_dir=directory)
    return ReportedAnalysis(result, out, v)


REPORT_FILE = "report.html"
"""The report's name in results/<exp>/ (`mira analyze` and `mira report` write it)."""


@dataclass(frozen=True)
class ReportedAnalysis:
    """An analysis result (`mira.analysis.analyze.AnalysisResult`, whose attributes it
    passes through) and the HTML report written from it."""

    result: Any
    report: Path
    validation: Validation
    """The `mira validate` state the analysis checked before it ran (and the report shows)."""

    def __getattr__(self, name: str) -> Any:
        """The analysis result's attribute (tables, figures, records_used, ...)."""
        if name in ("result", "validation"):
            raise AttributeError(name)
        return getattr(self.result, name)

    def text(self, brief: bool = False) -> str:
        """The tables (only the headline ones, without notes, when `brief`), the figure paths
        and the report path."""
        body = self.result.brief_text() if brief else self.result.text()
        return body + f"report: {self.report}\n"


def manifest_hash(directory: Path) -> str:
    """The `manifest_sha256` line of a frozen manifest.yaml ("" when it has none)."""
    for line in (Path(directory) / MANIFEST_FILE).read_text(encoding="utf-8").splitlines():
        key, sep, value = line.partition(":")
        if sep and key.strip() == "manifest_sha256":
            return value.strip().strip("'\"")
    return ""


def write_report(out: Path, result: Any, validation: Validation, records: Any, *,
                 experiment: str, title: str, factor: str, manifest_dir: Path) -> Path:
    """Write the self-contained HTML report of an analysis result (atomically); its path."""
    from mira.report import ReportInputs, render_report
    from mira.util.atomic import write_text_atomic

    inputs = ReportInputs(
        experiment=experiment, title=title, factor=factor, tables=result.tables,
        figures=result.figures, records_used=result.records_used,
        records_expected=result.records_expected, records_missing=result.records_missing,
        manifest_sha256=manifest_hash(manifest_dir),
        validation_errors=tuple(validation.errors),
        validation_warnings=tuple(validation.warnings),
        results_checked=validation.results_checked, records=records,
        analysis=result.experiment)
    write_text_atomic(out, render_report(inputs))
    return out


@dataclass
class Repair:
    """What `mira repair` did: the part files moved aside and the readable parts left."""

    records_dir: Path
    quarantine_dir: Path
    moved: list[tuple[Path, Path, str]] = field(default_factory=list)
    """(from, to, why) of each part file moved into quarantine."""
    kept: int = 0
    """Readable part files left in place, untouched."""
    superseded: int = 0
    """Records of run keys the manifest no longer has, moved to results/EXP/superseded/."""
    superseded_file: Path | None = None


def repair_results(experiment: str, results_dir: Path = RESULTS_DIR,
                   manifests_dir: Path = MANIFESTS_DIR) -> Repair:
    """Move an experiment's unreadable or foreign part files into results/<exp>/quarantine/,
    and, when its manifest is frozen, the records of run keys it no longer has (e.g. a
    plug-in's previous version) into results/<exp>/superseded/ (kept, never deleted; readable
    parts untouched), under the run lock, so `mira run` can resume and rerun their keys.
    InputError when a results path is a file."""
    from mira.errors import InputError
    from mira.records.parts import (
        part_files,
        quarantine_dir,
        quarantine_parts,
        results_layout_problem,
    )
    from mira.records.schema import records_dir
    from mira.run.store import exclusive, lock_path, supersede_rows

    name = Path(experiment).stem
    problem = results_layout_problem(Path(results_dir), name)
    if problem:
        raise InputError(problem)
    rdir = records_dir(Path(results_dir), name)
    out = Repair(rdir, quarantine_dir(rdir))
    if not rdir.is_dir():
        return out
    with exclusive(lock_path(Path(results_dir), name)):  # the runner's own lock
        out.moved = quarantine_parts(rdir)
        directory = manifest_dir(name, manifests_dir)
        if (directory / MANIFEST_FILE).exists():
            known = {r.run_key for r in load_manifest(directory).runs}
            out.superseded, out.superseded_file = supersede_rows(rdir, known)
        out.kept = len(part_files(rdir))
    return out


PAPER_EXPERIMENTS = tuple(f"exp{i}" for i in range(1, 10))
"""The campaigns of the paper, in its order (`mira paper`)."""


def run_paper(experiments: Sequence[str] = PAPER_EXPERIMENTS,
              experiments_dir: Path = EXPERIMENTS_DIR, manifests_dir: Path = MANIFESTS_DIR,
              results_dir: Path = RESULTS_DIR, *, jobs: int = 2, measure_memory: bool = True,
              progress: bool = True) -> tuple[list, Path]:
    """Run, validate, analyse and report every campaign, then write results/index.html
    linking the reports; returns the index entries and the page's path."""
    import time

    from mira.report.index import PaperEntry, render_index
    from mira.run.campaign import run_campaign
    from mira.util.atomic import write_text_atomic

    entries = []
    t_all = time.perf_counter()
    for name in experiments:
        t0 = time.perf_counter()
        manifest = ensure_manifest(name, experiments_dir, manifests_dir)
        summary = run_campaign(manifest, results_dir, jobs=jobs, progress=progress,
                               measure_memory=measure_memory,
                               plugin_dir=experiment_path(name, experiments_dir).parent)
        result = analyze_experiment(name, experiments_dir, manifests_dir, results_dir)
        validation = result.validation  # validated once, by the analysis
        report = Path(result.report).resolve().relative_to(Path(results_dir).resolve())
        entries.append(PaperEntry(
            manifest.experiment, load_definition(name, experiments_dir).title, summary.ran,
            summary.errors, summary.wall_s, time.perf_counter() - t0, not validation.errors,
            len(validation.errors), report.as_posix()))
    index = Path(results_dir) / "index.html"
    write_text_atomic(index, render_index(entries, time.perf_counter() - t_all))
    return entries, index


# --------------------------------------------------------------------------- mira init

DATASETS_DIR = Path("data")
"""Where the map datasets the definitions read live, in the data root and the study folder:
data/<kind>/<dataset>/ (e.g. data/maps/movingai/, with its README, licence and SHA256SUMS)."""


def _file_entries(definition: Path) -> list[str]:
    """The `maps: files:` paths of a definition, as written (relative to its folder)."""
    import yaml

    try:
        doc = yaml.safe_load(definition.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return []
    maps = doc.get("maps") if isinstance(doc, dict) else None
    files = maps.get("files") if isinstance(maps, dict) else None
    out = []
    for entry in files if isinstance(files, list) else []:
        path = entry.get("path") if isinstance(entry, dict) else entry
        if isinstance(path, str):
            out.append(path)
    return out


def referenced_datasets(source: Path) -> dict[Path, list[str]]:
    """The dataset folders (relative to `source`, e.g. data/maps/movingai) that the
    definitions in source/experiments/ read maps from -> the definitions reading them.
    InputError when a definition names a file under data/ that is not there."""
    from mira.errors import InputError

    source = Path(source).resolve()
    root = source / DATASETS_DIR
    out: dict[Path, list[str]] = {}
    for definition in sorted((source / EXPERIMENTS_DIR).glob("*.yaml")):
        for entry in _file_entries(definition):
            target = (definition.parent / entry).resolve()
            if not target.is_relative_to(root):
                continue                              # the study's own maps/, a placeholder
            rel = target.relative_to(source)
            if len(rel.parts) < 4:
                raise InputError(f"{definition.name}: maps file {entry} is not inside a "
                                 f"dataset folder {DATASETS_DIR}/<kind>/<dataset>/")
            if not target.is_file():
                raise InputError(f"{definition.name}: maps file {entry} is not in the "
                                 f"installed data ({target}): reinstall mira")
            names = out.setdefault(Path(*rel.parts[:3]), [])
            if definition.stem not in names:
                names.append(definition.stem)
    return out


def _dataset_files(source: Path, dataset: Path) -> list[Path]:
    """Every file of a dataset folder (maps, scenarios, README, licences, SHA256SUMS),
    relative to `source`, in sorted order."""
    folder = Path(source) / dataset
    return sorted(p.relative_to(source) for p in folder.rglob("*") if p.is_file())


def data_readme_section(datasets: dict[Path, list[str]]) -> str:
    """The study README's paragraph on the copied map datasets."""
    if not datasets:
        return ""
    import textwrap

    def fill(text: str, indent: str = "") -> str:
        return textwrap.fill(text, 95, subsequent_indent=indent, break_on_hyphens=False)

    parts = [fill("The maps the definitions read: `mira init` copied every dataset folder a "
                  "definition's `files:` names, with its README (sources, licence), scenario "
                  "files and `SHA256SUMS`, so the `../data/...` paths resolve from "
                  "`experiments/`:"), ""]
    for dataset, names in datasets.items():
        folder = dataset.as_posix()
        parts.append(fill(f"- `{folder}/`: read by " + ", ".join(f"`{n}`" for n in sorted(names))
                          + f" (check: `cd {folder} && sha256sum -c SHA256SUMS`)", "  "))
    parts += ["", "`mira list` also needs the map of `my-study.yaml`.", ""]
    return "\n".join(parts)


def init_study_folder(root: Path, *, force: bool = False, has_report: bool = False,
                      source: Path | None = None):
    """`mira init`: the study folder of `mira.campaign.study.init_study` (definitions,
    manifests, template, README), plus a copy of every map dataset the definitions read
    (data/<kind>/<dataset>/, see `referenced_datasets`), so their `files:` paths resolve
    inside the folder. Like the rest, with `force` only missing files are added."""
    import shutil

    from mira.campaign.study import add_file, data_root, init_study, readme_text

    src = Path(source) if source is not None else data_root()
    datasets = referenced_datasets(src)                 # before writing anything
    out = init_study(root, force=force, has_report=has_report, source=src)
    for dataset in datasets:
        for rel in _dataset_files(src, dataset):
            add_file(out, rel, lambda tmp, rel=rel: shutil.copyfile(src / rel, tmp))
    readme = Path("README.md")
    if readme in out.written and datasets:         # ours, just written: say what was copied
        (out.root / readme).write_text(readme_text(has_report, data_readme_section(datasets)))
    return out
