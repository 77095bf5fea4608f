"""`mira report`: the campaign's analysis as one self-contained HTML page."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from mira.cli.common import (
    AllowIncompleteOpt,
    ExpArg,
    ExperimentsDirOpt,
    JobsOpt,
    ManifestsDirOpt,
    ResamplesOpt,
    ResultsDirOpt,
    SeedOpt,
)
from mira.errors import InputError
from mira.util.folders import EXPERIMENTS_DIR, MANIFESTS_DIR, RESULTS_DIR


def report_cmd(
    experiment: ExpArg,
    out: Annotated[Path | None, typer.Option(
        "--out", help="HTML file to write (default: results/EXP/report.html).",
        show_default=False)] = None,
    resamples: ResamplesOpt = None,
    seed: SeedOpt = 0,
    allow_incomplete: AllowIncompleteOpt = False,
    experiments_dir: ExperimentsDirOpt = EXPERIMENTS_DIR,
    manifests_dir: ManifestsDirOpt = MANIFESTS_DIR,
    results_dir: ResultsDirOpt = RESULTS_DIR,
) -> None:
    """Analyse EXP (as `mira analyze`) and write one self-contained HTML report: title, record
    counts, validation state, every table and figure, paper vs ours, and provenance."""
    from mira.pipeline import analyze_experiment

    if out is not None and out.is_dir():
        raise InputError(f"--out {out}: is a folder, not a file")
    if out is not None and out.suffix.lower() not in (".html", ".htm"):
        raise InputError(f"--out {out}: expected a file ending in .html")
    result = analyze_experiment(experiment, experiments_dir, manifests_dir, results_dir,
                                resamples=resamples, seed=seed,
                                allow_incomplete=allow_incomplete, report=out)
    typer.echo(f"wrote {result.report} ({len(result.tables)} tables, {len(result.figures)} "
               f"figures, {result.records_used} records)")


def paper_cmd(
    experiments: Annotated[str | None, typer.Option(
        help="Comma-separated campaigns (default: exp1 ... exp9, the whole paper).")] = None,
    jobs: JobsOpt = 2,
    memory: Annotated[bool, typer.Option(
        "--memory/--no-memory", help="Record each run's planning memory (RSS growth).")
    ] = True,
    experiments_dir: ExperimentsDirOpt = EXPERIMENTS_DIR,
    manifests_dir: ManifestsDirOpt = MANIFESTS_DIR,
    results_dir: ResultsDirOpt = RESULTS_DIR,
) -> None:
    """Run, validate, analyse and report every campaign of the paper (resuming what is
    recorded), then write results/index.html linking the nine reports."""
    from mira.pipeline import PAPER_EXPERIMENTS, run_paper

    names = ([e.strip() for e in experiments.split(",") if e.strip()] if experiments
             else list(PAPER_EXPERIMENTS))
    entries, index = run_paper(names, experiments_dir, manifests_dir, results_dir, jobs=jobs,
                               measure_memory=memory)
    for e in entries:
        typer.echo(f"{e.experiment:10s} {e.runs:7,d} runs, {e.errors} errors, "
                   f"{e.total_s:7.1f} s, {'clean' if e.clean else 'PROBLEMS'}: {e.report}")
    total = sum(e.total_s for e in entries)
    typer.echo(f"{len(entries)} campaigns in {total / 60:.1f} min -> {index}")
