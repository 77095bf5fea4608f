"""`mira list / freeze / validate / run / analyze`: the campaign commands."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from mira.cli.common import (
    ExpArg,
    ExperimentsDirOpt,
    ManifestsDirOpt,
    ResultsDirOpt,
    app,
)
from mira.errors import InputError


@app.command("list")
def list_cmd(experiments_dir: ExperimentsDirOpt = Path("experiments")) -> None:
    """List the experiment definitions: run keys, records and the measured run time."""
    from mira.campaign.expand import list_experiments

    rows = list_experiments(experiments_dir)
    typer.echo(f"{'experiment':14s} {'run keys':>9s} {'records':>9s}  {'run time':14s}  title")
    for r in rows:
        typer.echo(f"{r.name:14s} {r.run_keys:9,d} {r.records:9,d}  {r.runtime or '-':14s}  "
                   f"{r.title}")


@app.command("freeze")
def freeze_cmd(experiment: ExpArg, experiments_dir: ExperimentsDirOpt = Path("experiments"),
               manifests_dir: ManifestsDirOpt = Path("manifests")) -> None:
    """Freeze an experiment: build its maps and missions and write a hashed manifest."""
    from mira.campaign.manifest import load_manifest
    from mira.workspace import freeze_experiment

    out = freeze_experiment(experiment, experiments_dir, manifests_dir)
    m = load_manifest(out)
    typer.echo(f"froze {m.experiment} into {out}/: {len(m.maps)} maps, {len(m.missions)} "
               f"missions, {len(m.runs):,d} run keys ({m.expected_records:,d} records)")


@app.command("validate")
def validate_cmd(experiment: ExpArg, experiments_dir: ExperimentsDirOpt = Path("experiments"),
                 manifests_dir: ManifestsDirOpt = Path("manifests"),
                 results_dir: ResultsDirOpt = Path("results")) -> None:
    """Check a frozen manifest (and its results, if any). Exit 0 clean, 1 problems found."""
    from mira.workspace import validate_experiment

    v = validate_experiment(experiment, experiments_dir, manifests_dir, results_dir)
    for msg in v.warnings:
        typer.echo(f"warning: {msg}")
    for msg in v.errors:
        typer.echo(f"problem: {msg}")
    scope = "manifest and results" if v.results_checked else "manifest (no results yet)"
    if v.errors:
        typer.echo(f"{len(v.errors)} problem(s) found in the {scope}")
        raise typer.Exit(1)
    typer.echo(f"clean: {scope}")


@app.command("run")
def run_cmd(
    experiment: ExpArg,
    jobs: Annotated[int, typer.Option("--jobs", "-j", help="Parallel workers.")] = 2,
    backend: Annotated[str, typer.Option(help="loky (this machine) or dask (a cluster).")
                       ] = "loky",
    address: Annotated[str | None, typer.Option(
        help="Dask scheduler address, e.g. tcp://HOST:8786 (with --backend dask).")] = None,
    limit: Annotated[int | None, typer.Option(help="Run at most N pending keys.")] = None,
    algorithms: Annotated[str | None, typer.Option(
        help="Only these algorithms, comma-separated.")] = None,
    retry_errors: Annotated[bool, typer.Option(
        "--retry-errors", help="Rerun the keys whose record has status error.")] = False,
    memory: Annotated[bool, typer.Option(
        "--memory/--no-memory", help="Measure peak memory in a separate untimed pass.")
    ] = True,
    experiments_dir: ExperimentsDirOpt = Path("experiments"),
    manifests_dir: ManifestsDirOpt = Path("manifests"),
    results_dir: ResultsDirOpt = Path("results"),
) -> None:
    """Run an experiment's keys in parallel (resumes: recorded keys are skipped)."""
    from mira.run.campaign import run_campaign
    from mira.workspace import ensure_manifest

    if jobs < 1:
        raise InputError(f"--jobs {jobs}: must be at least 1")
    if backend not in ("loky", "dask"):
        raise InputError(f"--backend {backend}: choose loky or dask")
    if backend == "dask" and not address:
        raise InputError("--backend dask needs --address tcp://HOST:PORT")
    if limit is not None and limit < 0:
        raise InputError(f"--limit {limit}: must not be negative")
    algs = [a.strip() for a in algorithms.split(",") if a.strip()] if algorithms else None
    if algs:
        from mira.planners.registry import get_spec

        for a in algs:
            get_spec(a)
    manifest = ensure_manifest(experiment, experiments_dir, manifests_dir)
    summary = run_campaign(manifest, results_dir, jobs=jobs, backend=backend, address=address,
                           limit=limit, algorithms=algs, retry_errors=retry_errors,
                           progress=True, measure_memory=memory)
    typer.echo(f"{manifest.experiment}: {summary.ran} runs done, {summary.skipped_done} already "
               f"recorded, {summary.errors} errors, {summary.wall_s:.1f} s -> "
               f"{summary.records_dir}")


@app.command("analyze")
def analyze_cmd(
    experiment: ExpArg,
    resamples: Annotated[int | None, typer.Option(
        help="Bootstrap resamples (default: the manifest's protocol).")] = None,
    seed: Annotated[int, typer.Option(help="Seed of the bootstrap and Monte-Carlo draws.")] = 0,
    allow_incomplete: Annotated[bool, typer.Option(
        "--allow-incomplete", help="Analyse even when records are missing (tables say so).")
    ] = False,
    experiments_dir: ExperimentsDirOpt = Path("experiments"),
    manifests_dir: ManifestsDirOpt = Path("manifests"),
    results_dir: ResultsDirOpt = Path("results"),
) -> None:
    """Tables and figures of an experiment's records (results/EXP/tables, figures)."""
    from mira.workspace import analyze_experiment

    if resamples is not None and resamples < 100:
        raise InputError(f"--resamples {resamples}: use at least 100")
    result = analyze_experiment(experiment, experiments_dir, manifests_dir, results_dir,
                                resamples=resamples, seed=seed,
                                allow_incomplete=allow_incomplete)
    typer.echo(result.text())
