"""`mira list / freeze / validate / run / analyze / repair`: the campaign commands."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from mira.cli.common import (
    AllowIncompleteOpt,
    ExpArg,
    ExperimentsDirOpt,
    ManifestsDirOpt,
    ResamplesOpt,
    ResultsDirOpt,
    SeedOpt,
    number_option,
)
from mira.errors import InputError
from mira.util.folders import EXPERIMENTS_DIR, MANIFESTS_DIR, RESULTS_DIR


def list_cmd(experiments_dir: ExperimentsDirOpt = EXPERIMENTS_DIR) -> None:
    """List the experiment definitions: run keys, records and the measured run time."""
    from mira.campaign.expand import list_experiments

    rows = list_experiments(experiments_dir)
    typer.echo(f"{'experiment':14s} {'run keys':>9s} {'records':>9s}  {'run time':14s}  title")
    for r in rows:
        if r.problem:
            typer.echo(f"{r.name:14s} {'-':>9s} {'-':>9s}  {'-':14s}  cannot be listed: "
                       f"{r.problem}")
            continue
        typer.echo(f"{r.name:14s} {r.run_keys:9,d} {r.records:9,d}  {r.runtime or '-':14s}  "
                   f"{r.title}")


def freeze_cmd(experiment: ExpArg, experiments_dir: ExperimentsDirOpt = EXPERIMENTS_DIR,
               manifests_dir: ManifestsDirOpt = MANIFESTS_DIR) -> None:
    """Freeze an experiment: build its maps and missions and write a hashed manifest."""
    from mira.campaign.manifest import load_manifest
    from mira.pipeline import freeze_experiment

    out = freeze_experiment(experiment, experiments_dir, manifests_dir)
    m = load_manifest(out)
    typer.echo(f"froze {m.experiment} into {out}/: {len(m.maps)} maps, {len(m.missions)} "
               f"missions, {len(m.runs):,d} run keys ({m.expected_records:,d} records)")


def validate_cmd(
    experiment: ExpArg,
    deep: Annotated[bool, typer.Option(
        "--deep", help="Also rebuild every map and mission from its spec and compare the "
                       "content, re-validate every record's waypoints (not only the ok ones) "
                       "and recompute every A* reference length.")] = False,
    experiments_dir: ExperimentsDirOpt = EXPERIMENTS_DIR,
    manifests_dir: ManifestsDirOpt = MANIFESTS_DIR,
    results_dir: ResultsDirOpt = RESULTS_DIR,
) -> None:
    """Check a frozen manifest (and its results, if any). Exit 0 clean, 1 problems found."""
    from mira.pipeline import validate_experiment

    v = validate_experiment(experiment, experiments_dir, manifests_dir, results_dir, deep=deep)
    for msg in v.warnings:
        typer.echo(f"warning: {msg}")
    for msg in v.errors:
        typer.echo(f"problem: {msg}")
    scope = "manifest and results" if v.results_checked else "manifest (no results yet)"
    if deep:
        scope += " (deep)"
    if v.errors:
        typer.echo(f"{len(v.errors)} problem(s) found in the {scope}")
        raise typer.Exit(1)
    typer.echo(f"clean: {scope}")


def run_cmd(
    experiment: ExpArg,
    jobs: Annotated[int, number_option(
        "--jobs", "-j", help="Parallel workers (loky: at most the CPUs available and the "
                             "runs pending).")] = 2,
    backend: Annotated[str, typer.Option(help="loky (this machine) or dask (a cluster).")
                       ] = "loky",
    address: Annotated[str | None, typer.Option(
        help="Dask scheduler address, e.g. tcp://HOST:8786 (with --backend dask).")] = None,
    limit: Annotated[int | None, number_option(
        "--limit", help="Run at most N pending keys.")] = None,
    algorithms: Annotated[str | None, typer.Option(
        help="Only these algorithms, comma-separated.")] = None,
    retry_errors: Annotated[bool, typer.Option(
        "--retry-errors", help="Rerun the keys whose record has status error.")] = False,
    memory: Annotated[bool, typer.Option(
        "--memory/--no-memory",
        help="Record mem_growth_mb: the worker's RSS growth during the timed planning call "
             "(Linux /proc; without a writable /proc/self/clear_refs, a separate untimed "
             "tracemalloc pass); growth, not a per-run peak (memory the worker reuses is not "
             "counted). held_bytes and the machine load are recorded either way.")
    ] = True,
    experiments_dir: ExperimentsDirOpt = EXPERIMENTS_DIR,
    manifests_dir: ManifestsDirOpt = MANIFESTS_DIR,
    results_dir: ResultsDirOpt = RESULTS_DIR,
) -> None:
    """Run an experiment's keys in parallel (resumes: recorded keys are skipped).

    SIGTERM, like Ctrl-C, writes the records already computed before exiting (code 143)."""
    from mira.campaign.definition import experiment_path
    from mira.pipeline import ensure_manifest
    from mira.run.campaign import SIGTERM_EXIT_CODE, RunTerminated, run_campaign
    from mira.run.store import check_results_folder

    if backend not in ("loky", "dask"):
        raise InputError(f"--backend {backend}: choose loky or dask")
    if backend == "dask" and not address:
        raise InputError("--backend dask needs --address tcp://HOST:PORT")
    algs = [a.strip() for a in algorithms.split(",") if a.strip()] if algorithms else None
    check_results_folder(results_dir)  # before freezing: a file there fails fast
    manifest = ensure_manifest(experiment, experiments_dir, manifests_dir)
    try:
        summary = run_campaign(manifest, results_dir, jobs=jobs, backend=backend,
                               address=address, limit=limit, algorithms=algs,
                               retry_errors=retry_errors, progress=True, measure_memory=memory,
                               plugin_dir=experiment_path(experiment, experiments_dir).parent)
    except RunTerminated:
        typer.echo(f"mira run: terminated by SIGTERM; the records computed so far are written, "
                   f"`mira run {manifest.experiment}` resumes", err=True)
        raise typer.Exit(SIGTERM_EXIT_CODE) from None
    typer.echo(f"{manifest.experiment}: {summary.ran} runs done, {summary.skipped_done} already "
               f"recorded, {summary.errors} errors, {summary.wall_s:.1f} s -> "
               f"{summary.records_dir}")
    if summary.worker_deaths:
        typer.echo(f"{manifest.experiment}: {summary.worker_deaths} worker death(s); "
                   f"{summary.died} run(s) turned into error records (their worker died again "
                   f"when rerun alone), {summary.rerun_alone - summary.died} in-flight run(s) "
                   "rerun alone and recorded normally")


def analyze_cmd(
    experiment: ExpArg,
    resamples: ResamplesOpt = None,
    seed: SeedOpt = 0,
    allow_incomplete: AllowIncompleteOpt = False,
    experiments_dir: ExperimentsDirOpt = EXPERIMENTS_DIR,
    manifests_dir: ManifestsDirOpt = MANIFESTS_DIR,
    results_dir: ResultsDirOpt = RESULTS_DIR,
    brief: Annotated[bool, typer.Option(
        "--brief", help="Print only the headline tables, without notes (every table, note "
        "and figure is still written).")] = False,
) -> None:
    """Tables and figures of an experiment's records (results/EXP/tables, figures)."""
    from mira.pipeline import analyze_experiment

    result = analyze_experiment(experiment, experiments_dir, manifests_dir, results_dir,
                                resamples=resamples, seed=seed,
                                allow_incomplete=allow_incomplete)
    typer.echo(result.text(brief=brief))


def repair_cmd(experiment: ExpArg, results_dir: ResultsDirOpt = RESULTS_DIR,
               manifests_dir: ManifestsDirOpt = MANIFESTS_DIR) -> None:
    """Move unreadable or foreign record part files into results/EXP/quarantine/, and records
    of run keys the frozen manifest no longer has (e.g. a plug-in's previous version) into
    results/EXP/superseded/ (kept, never deleted; readable parts untouched), so `mira run EXP`
    resumes and reruns their keys."""
    from mira.pipeline import repair_results

    rep = repair_results(experiment, results_dir, manifests_dir)
    for src, dest, why in rep.moved:
        typer.echo(f"quarantined {src} -> {dest} ({why})")
    if rep.superseded:
        typer.echo(f"moved {rep.superseded} record(s) of run keys not in the manifest to "
                   f"{rep.superseded_file} (kept, not analysed)")
    if not rep.moved and not rep.superseded:
        typer.echo(f"nothing to repair: {rep.kept} part file(s) in {rep.records_dir} are "
                   "readable")
        return
    if rep.moved:
        opt = "" if results_dir == RESULTS_DIR else f" --results-dir {results_dir}"
        typer.echo(f"moved {len(rep.moved)} part file(s) to {rep.quarantine_dir}/ (kept, "
                   f"nothing deleted); {rep.kept} readable part file(s) untouched; `mira run "
                   f"{Path(experiment).stem}{opt}` reruns their keys")
