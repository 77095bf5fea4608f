"""`mira check-planner`: run the planner contract's rules (mira.evaluate.conformance)."""

from __future__ import annotations

from typing import Annotated

import typer

from mira.cli.common import JsonOpt, print_json


def check_planner(
    target: Annotated[str | None, typer.Argument(
        help="An algorithm name (see `mira algorithms`) or a plug-in class module:Class / "
             "file.py:Class (importable from the current folder).", show_default=False)] = None,
    command: Annotated[str | None, typer.Option(
        help='An external planner program speaking JSON Lines, e.g. "./my_planner --flag" '
             "(instead of TARGET; run in the current folder).")] = None,
    profile: Annotated[list[str], typer.Option(
        "--profile", help="Check only this profile (repeatable; default: every one).")
    ] = [],  # noqa: B006
    rule: Annotated[list[str], typer.Option(
        "--rule", help="Check only this rule (repeatable; default: every one).")
    ] = [],  # noqa: B006
    as_json: JsonOpt = False,
) -> None:
    """Check a planner against the contract every MIRA planner follows, on a tiny map: one
    line per profile and rule (pass, fail or skip, and why). Exit status 1 when a rule fails."""
    from pathlib import Path

    from mira.evaluate.conformance import FAIL, RULES
    from mira.evaluate.conformance import check_planner as run_checks

    results = run_checks(target, command, profiles=profile or None, rules=rule or None,
                         base_dir=Path.cwd())
    failed = [r for r in results if r.outcome == FAIL]
    if as_json:
        print_json({"target": target or command, "rules": list(RULES),
                    "results": [vars(r) for r in results], "failed": len(failed)})
    else:
        for r in results:
            why = f"  {r.reason}" if r.reason else ""
            typer.echo(f"{r.outcome:4s}  {r.profile}/{r.rule}{why}")
        counts = {o: sum(r.outcome == o for r in results) for o in ("pass", "fail", "skip")}
        typer.echo(f"{target or command}: {counts['pass']} passed, {counts['fail']} failed, "
                   f"{counts['skip']} skipped")
    if failed:
        raise typer.Exit(1)
