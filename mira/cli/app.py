"""The `mira` command line: parses arguments and calls library functions; nothing more.

Bad input raises `mira.errors.InputError`; `main` turns it into one line on stderr and exit
code 2. Output files are written atomically, only after all the work succeeded. The commands
live in `maps`, `campaign` and `plan`; importing them registers them on the shared app.
"""

from __future__ import annotations

import sys

import typer

import mira.cli.check_planner  # noqa: F401  (registers `mira check-planner`)
import mira.cli.init  # noqa: F401  (registers `mira init`)
import mira.cli.records_export  # noqa: F401  (registers `mira export`)
from mira.cli import campaign, maps, plan  # noqa: F401  (registers the commands)
from mira.cli import report as _report  # noqa: F401  (registers `mira report`)
from mira.cli.common import app
from mira.errors import InputError


def main(argv: list[str] | None = None) -> None:
    """Console entry point: bad input -> one message on stderr, exit 2."""
    try:
        app(args=argv, prog_name="mira")
    except InputError as exc:
        typer.echo(f"mira: error: {exc}", err=True)
        sys.exit(2)


if __name__ == "__main__":
    main()
