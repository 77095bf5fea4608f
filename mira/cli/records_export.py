"""`mira export EXP --format ompl`: a campaign's records as files for other tools."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from mira.cli.common import ExpArg, ExperimentsDirOpt, ManifestsDirOpt, ResultsDirOpt
from mira.errors import InputError
from mira.util.folders import EXPERIMENTS_DIR, MANIFESTS_DIR, RESULTS_DIR

FORMATS = ("ompl",)
"""The export formats: `ompl`, OMPL benchmark logs (Planner Arena, docs/planner-arena.md)."""


def export_cmd(
    experiment: ExpArg,
    fmt: Annotated[str, typer.Option(
        "--format", help="ompl: one OMPL benchmark log per mission, for OMPL's "
                         "ompl_benchmark_statistics.py and Planner Arena.",
        show_default=False)],
    out: Annotated[Path | None, typer.Option(
        help="Output folder (default: results/EXP/ompl).", show_default=False)] = None,
    experiments_dir: ExperimentsDirOpt = EXPERIMENTS_DIR,
    manifests_dir: ManifestsDirOpt = MANIFESTS_DIR,
    results_dir: ResultsDirOpt = RESULTS_DIR,
) -> None:
    """Export an experiment's records (all that are recorded) in another tool's format."""
    if fmt not in FORMATS:
        raise InputError(f"--format {fmt}: unknown format; choose from {', '.join(FORMATS)}")
    from mira.records.ompl_export import export_ompl

    done = export_ompl(experiment, manifests_dir, results_dir, out, experiments_dir)
    typer.echo(f"wrote {len(done.files)} OMPL benchmark log(s) to {done.out_dir}/: "
               f"{done.runs:,d} runs (of {done.expected_runs:,d} run keys), "
               f"{len(done.planners)} planners")
    if done.others:
        typer.echo(f"warning: {len(done.others)} other .log file(s) in {done.out_dir} are not "
                   f"from this export (left untouched), e.g. {done.others[0].name}")
    typer.echo(f"load them: ompl_benchmark_statistics.py -d benchmark.db {done.out_dir}/*.log")
