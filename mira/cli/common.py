"""What every command module shares: argument types, option parsers and output helpers."""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any

import typer

from mira.campaign.bounds import bound, check_option
from mira.campaign.spec import Limits
from mira.errors import InputError

MapArg = Annotated[
    Path,
    typer.Argument(help="Map file: .npy, Moving AI .map, ROS .yaml (+ image), .png or .pgm.",
                   show_default=False),
]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print JSON instead of text.")]


def require_suffix(path: Path | None, suffixes: tuple[str, ...], option: str) -> None:
    if path is not None and path.suffix.lower() not in suffixes:
        raise InputError(f"{option} {path}: expected a file ending in {' or '.join(suffixes)}")


_PAIR = re.compile(r"\[\s*(-?\d+),\s*(-?\d+)\s*\]")


def print_json(doc: object) -> None:
    """Indented JSON with [row, col] pairs kept on one line."""
    text = json.dumps(doc, indent=2, allow_nan=False)
    typer.echo(_PAIR.sub(r"[\1, \2]", text))


def parse_params(items: list[str]) -> dict[str, str]:
    params: dict[str, str] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise InputError(f"--param '{item}': expected KEY=VALUE")
        params[key.strip()] = value.strip()
    return params


ExpArg = Annotated[str, typer.Argument(
    help="Experiment name (exp1 ... exp9, smoke, ...) or a path to its YAML.",
    show_default=False)]
ExperimentsDirOpt = Annotated[Path, typer.Option(
    "--experiments-dir", help="Folder of experiment definitions.")]
ManifestsDirOpt = Annotated[Path, typer.Option(
    "--manifests-dir", help="Folder of frozen manifests.")]
ResultsDirOpt = Annotated[Path, typer.Option("--results-dir", help="Folder of run results.")]


def bounded(option: str, limits: Limits | None = None) -> Callable[[Any], int | float]:
    """The `parser=` of a numeric option: its value within the range declared for it in
    `mira.campaign.bounds.BOUNDS` (under the size budget `limits`, if given). A bad value is an
    InputError (`--seed -1: must be an integer in [0, ...]`): one line, exit 2, raised while
    the arguments are parsed, before the command does anything."""

    def parse(text: Any) -> int | float:
        return check_option(option, text, limits)

    parse.__name__ = f"bounded({option})"
    parse.option, parse.limits = option, limits  # read by tests/campaign/test_bounds.py
    return parse


def number_option(option: str, *aliases: str, limits: Limits | None = None,
                  **kwargs: Any) -> Any:
    """`typer.Option` of a numeric option, parsed by `bounded(option)`."""
    metavar = "<int>" if bound(option).kind is int else "<float>"
    return typer.Option(option, *aliases, parser=bounded(option, limits), metavar=metavar,
                        **kwargs)


ResamplesOpt = Annotated[int | None, number_option(
    "--resamples", help="Bootstrap resamples (default: the manifest's protocol).")]
SeedOpt = Annotated[int, number_option("--seed",
                                       help="Seed of the bootstrap and Monte-Carlo draws.")]
AllowIncompleteOpt = Annotated[bool, typer.Option(
    "--allow-incomplete", help="Analyse even when records are missing (tables say so).")]
JobsOpt = Annotated[int, number_option("--jobs", "-j", help="Parallel workers.")]
