"""The index page of `mira paper`: one line per campaign, linking its report."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from mira.report.html import CSS, esc


@dataclass(frozen=True)
class PaperEntry:
    """One campaign of `mira paper`: what ran, how long, its validation and its report."""

    experiment: str
    title: str
    runs: int
    errors: int
    run_s: float
    total_s: float
    clean: bool
    problems: int
    report: str
    """The report's path relative to the index page."""


def render_index(entries: Sequence[PaperEntry], total_s: float) -> str:
    """The whole index page (inline CSS, no scripts, relative links only)."""
    rows = "".join(
        f"<tr><td><a href=\"{esc(e.report)}\">{esc(e.experiment)}</a></td><td>{esc(e.title)}"
        f"</td><td class=\"num\">{e.runs:,d}</td><td class=\"num\">{e.errors:,d}</td>"
        f"<td class=\"num\">{e.run_s:.1f}</td><td class=\"num\">{e.total_s:.1f}</td>"
        f"<td>{'clean' if e.clean else esc(f'{e.problems} problem(s)')}</td></tr>"
        for e in entries)
    return (f"<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>MIRA: the "
            f"paper's campaigns</title><style>{CSS}</style></head><body><h1>The paper's "
            f"campaigns</h1><p>{len(entries)} campaigns, {total_s / 60:.1f} min in all "
            f"(run, validate, analyse and report each).</p><table><thead><tr><th>campaign</th>"
            f"<th>title</th><th>runs done</th><th>errors</th><th>run s</th><th>total s</th>"
            f"<th>mira validate</th></tr></thead><tbody>{rows}</tbody></table></body></html>\n")
