"""The `mira` command line: parses arguments and calls library functions; nothing more.

Bad input raises `mira.errors.InputError`; `main` turns it into one line on stderr and exit
code 2. Output files are written atomically, only after all the work succeeded. Every command
is listed below, in the order `mira --help` shows them; the modules only define them.
"""

from __future__ import annotations

import sys
from typing import Annotated

import typer

from mira.cli import (
    campaign_commands,
    check_planner,
    init,
    maps,
    plan,
    records_export,
    report,
)
from mira.errors import InputError

app = typer.Typer(
    help="MIRA: ordered inspection-route planning and benchmarking on occupancy grids.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)
maps_app = typer.Typer(help="Generate, inspect and draw occupancy-grid maps.",
                       no_args_is_help=True)
missions_app = typer.Typer(help="Draw ordered inspection missions on a map.",
                           no_args_is_help=True)

COMMANDS = (
    ("list", campaign_commands.list_cmd),
    ("freeze", campaign_commands.freeze_cmd),
    ("validate", campaign_commands.validate_cmd),
    ("run", campaign_commands.run_cmd),
    ("analyze", campaign_commands.analyze_cmd),
    ("report", report.report_cmd),
    ("paper", report.paper_cmd),
    ("repair", campaign_commands.repair_cmd),
    ("export", records_export.export_cmd),
    ("init", init.init_cmd),
    ("algorithms", plan.algorithms),
    ("check-planner", check_planner.check_planner),
    ("plan", plan.plan),
    ("verify", plan.verify),
)
"""The top-level commands: (name, function)."""
MAPS_COMMANDS = (
    ("families", maps.maps_families),
    ("generate", maps.maps_generate),
    ("info", maps.maps_info),
    ("show", maps.maps_show),
    ("export", maps.maps_export),
)
MISSIONS_COMMANDS = (
    ("generate", maps.missions_generate),
)


def _version(value: bool) -> None:
    if value:
        from importlib.metadata import version

        typer.echo(f"mira {version('mira')}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True,
                                          help="Print the version and exit.")] = False,
) -> None:
    """MIRA: ordered inspection-route planning and benchmarking on occupancy grids."""


for _app, _commands in ((app, COMMANDS), (maps_app, MAPS_COMMANDS),
                        (missions_app, MISSIONS_COMMANDS)):
    for _name, _fn in _commands:
        _app.command(_name)(_fn)
app.add_typer(maps_app, name="maps")
app.add_typer(missions_app, name="missions")


def main(argv: list[str] | None = None) -> None:
    """Console entry point: bad input -> one message on stderr, exit 2."""
    try:
        app(args=argv, prog_name="mira")
    except InputError as exc:
        typer.echo(f"mira: error: {exc}", err=True)
        sys.exit(2)


if __name__ == "__main__":
    main()
