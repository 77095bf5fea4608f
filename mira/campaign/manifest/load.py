"""The two ways in: `load_manifest` (verify everything, then hand the runner a Manifest, or
raise InputError naming the file) and `check_manifest` (report every problem, never raise).
"""

from __future__ import annotations

from pathlib import Path

from mira.campaign.manifest.content_checks import _content_problems
from mira.campaign.manifest.layout import SCHEMAS, Manifest, Problem
from mira.campaign.manifest.read import (
    _decode,
    _Fatal,
    _file_problems,
    _protocol,
    _raise_errors,
    _read_doc,
    _read_tables,
)
from mira.campaign.spec import Design


def load_manifest(directory: Path) -> Manifest:
    """Load a frozen manifest after verifying every hash; InputError naming the file if bad."""
    directory = Path(directory)
    doc, problems = _read_doc(directory)
    problems += _file_problems(directory, doc)
    _raise_errors(problems)
    tables = _read_tables(directory, problems)
    _raise_errors(problems)
    contents = _decode(directory, doc, tables, problems)
    _raise_errors(problems)
    _raise_errors(_content_problems(contents, None))
    return Manifest(doc["experiment"], directory, _protocol(doc, directory), contents.maps,
                    contents.missions, contents.runs, doc["counts"]["expected_records"])


def check_manifest(directory: Path, design: Design | None = None) -> list[Problem]:
    """Every problem of a manifest directory (for `mira validate`); never raises for bad input."""
    directory = Path(directory)
    try:
        doc, problems = _read_doc(directory)
    except _Fatal as exc:
        return exc.problems
    problems += _file_problems(directory, doc)
    tables = _read_tables(directory, problems)
    if len(tables) < len(SCHEMAS):
        return problems
    contents = _decode(directory, doc, tables, problems)
    return problems + _content_problems(contents, design)
