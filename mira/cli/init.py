"""`mira init DIR`: a study folder outside the repository (mira.pipeline)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer


def init_cmd(
    directory: Annotated[Path, typer.Argument(
        help="The study folder to create (must not exist, or be empty).", show_default=False)],
    force: Annotated[bool, typer.Option(
        "--force", help="Use a non-empty folder: add only the missing files, overwrite "
                        "none.")] = False,
) -> None:
    """Create a study folder: the paper's definitions and frozen manifests, the map files
    they read (data/), a template for your own maps and a README; then run `mira
    run/validate/analyze` inside it."""
    from mira.pipeline import init_study_folder

    out = init_study_folder(directory, force=force, has_report=True)
    kept = f", kept {len(out.kept)} existing" if out.kept else ""
    typer.echo(f"initialised {directory}/: wrote {len(out.written)} files{kept} "
               f"(definitions, manifests and the maps they read, from {out.source})")
    typer.echo(f"next: cd {directory} && mira run smoke && mira validate smoke && "
               "mira analyze smoke  (see README.md)")
