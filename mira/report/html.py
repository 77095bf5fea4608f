"""One self-contained HTML page: inline CSS, figures as base64 data URIs, no scripts."""

from __future__ import annotations

import base64
import html
from collections.abc import Iterable, Sequence
from pathlib import Path

import pandas as pd

from mira.analysis.tables import Table, formatted
from mira.report.large_differences import RULE_TEXT, is_comparison, marks
from mira.report.model import ReportInputs
from mira.report.provenance_section import provenance_rows

MIME = {".png": "image/png", ".jpg": "image/jpeg", ".jpeg": "image/jpeg",
        ".gif": "image/gif", ".svg": "image/svg+xml"}
"""Figure suffix -> media type of its data URI."""

CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Helvetica,Arial,sans-serif;margin:0 auto;
max-width:1200px;padding:1.5em;color:#1b1f24;line-height:1.4}
h1{font-size:1.6em;margin-bottom:.2em}h2{border-bottom:2px solid #d0d7de;padding-bottom:.2em;
margin-top:1.8em}h3{margin-bottom:.3em}
table{border-collapse:collapse;margin:.5em 0;font-size:.9em}
th,td{border:1px solid #d0d7de;padding:.25em .6em;vertical-align:top}
th{background:#f0f3f6;text-align:left}td.num{text-align:right;font-variant-numeric:tabular-nums}
tbody tr:nth-child(even){background:#f8fafc}
caption{caption-side:top;text-align:left;font-weight:600;padding:.3em 0}
ul.notes{font-size:.85em;color:#4a5260;margin-top:.2em}
td.large{background:#ffd8cc;font-weight:600}td.missing{background:#eeeeee;color:#777}
.clean{color:#116329;font-weight:600}.problems{color:#b3261e;font-weight:600}
pre.lines{background:#fff5f5;border:1px solid #f0b8b8;padding:.6em;white-space:pre-wrap}
pre.warn{background:#fffbe6;border:1px solid #e8d9a0;padding:.6em;white-space:pre-wrap}
figure{margin:1em 0}figure img{max-width:100%;border:1px solid #d0d7de}
figcaption{font-size:.85em;color:#4a5260}dl.facts{display:grid;grid-template-columns:max-content
auto;gap:.2em 1em}dl.facts dt{font-weight:600}dl.facts dd{margin:0}
.legend span{padding:0 .4em}nav ul{columns:2}code{font-size:.95em}
"""


def esc(value: object) -> str:
    """Any value as HTML-escaped text (quotes included)."""
    return html.escape(str(value), quote=True)


def numeric_columns(frame: pd.DataFrame) -> list[bool]:
    """Per column: True when it holds numbers (right-aligned, as in the Markdown form)."""
    return [pd.api.types.is_numeric_dtype(frame[c]) and not pd.api.types.is_bool_dtype(frame[c])
            for c in frame.columns]


def data_uri(path: Path) -> str:
    """The file's bytes as a base64 data URI."""
    mime = MIME.get(path.suffix.lower(), "application/octet-stream")
    return f"data:{mime};base64,{base64.b64encode(path.read_bytes()).decode('ascii')}"


def anchor(name: str) -> str:
    """A fragment id for a table or figure name."""
    return "t-" + "".join(ch if ch.isalnum() or ch in "-_" else "-" for ch in name)


def table_html(table: Table) -> str:
    """One analysis table: caption (name: title), the formatted frame, its notes."""
    cols = [str(c) for c in table.frame.columns]
    numeric = numeric_columns(table.frame)
    rows = formatted(table)
    compare = is_comparison(table)
    row_marks = marks(table.frame) if compare else [""] * len(rows)
    marked = {"ours", "difference"}
    head = "".join(f"<th>{esc(c)}</th>" for c in cols)
    body = []
    for cells, mark in zip(rows, row_marks, strict=True):
        tds = []
        for col, text, num in zip(cols, cells, numeric, strict=True):
            classes = ["num"] if num else []
            if mark and col in marked:
                classes.append(mark)
            attr = f' class="{" ".join(classes)}"' if classes else ""
            tds.append(f"<td{attr}>{esc(text)}</td>")
        body.append("<tr>" + "".join(tds) + "</tr>")
    out = [f'<section id="{esc(anchor(table.name))}">',
           f"<table><caption>{esc(table.name)}: {esc(table.title)}</caption>",
           f"<thead><tr>{head}</tr></thead>", "<tbody>", *body, "</tbody></table>"]
    if compare:
        large = row_marks.count("large")
        missing = row_marks.count("missing")
        out.append(f'<p class="legend">{esc(RULE_TEXT)} Here: <span class="large-count">'
                   f"{large}</span> of {len(rows)} rows large, {missing} missing.</p>")
    if table.notes:
        out.append('<ul class="notes">' + "".join(f"<li>{esc(n)}</li>" for n in table.notes)
                   + "</ul>")
    out.append("</section>")
    return "\n".join(out)


def figure_html(path: Path) -> str:
    """One figure embedded as a data URI, captioned with its file name."""
    return (f'<figure id="{esc(anchor("fig-" + path.stem))}"><img src="{esc(data_uri(path))}" '
            f'alt="{esc(path.stem)}"><figcaption>{esc(path.name)}</figcaption></figure>')


def facts_html(pairs: Iterable[tuple[str, object]]) -> str:
    """A definition list of (label, value) pairs."""
    items = "".join(f"<dt>{esc(k)}</dt><dd>{esc(v)}</dd>" for k, v in pairs)
    return f'<dl class="facts">{items}</dl>'


def records_text(inp: ReportInputs) -> str:
    """Records used against expected, e.g. ``864 of 864 expected (0 missing)``."""
    if inp.records_expected is None:
        return f"{inp.records_used} records (no expected count)"
    text = f"{inp.records_used} used, {inp.records_expected} expected"
    return text + (f", {inp.records_missing} missing" if inp.records_missing else ", 0 missing")


def validation_html(inp: ReportInputs) -> str:
    """The `mira validate` state: clean, or its problem lines (and any warnings)."""
    scope = "manifest and results" if inp.results_checked else "manifest (no results yet)"
    if inp.validation_errors:
        out = [f'<p class="problems">{len(inp.validation_errors)} problem(s) found by '
               f"<code>mira validate {esc(inp.experiment)}</code>:</p>",
               '<pre class="lines">' + "\n".join(esc(m) for m in inp.validation_errors)
               + "</pre>"]
    else:
        out = [f'<p class="clean">clean: {esc(scope)} (<code>mira validate '
               f"{esc(inp.experiment)}</code>)</p>"]
    if inp.validation_warnings:
        out.append(f"<p>{len(inp.validation_warnings)} warning(s):</p>")
        out.append('<pre class="warn">' + "\n".join(esc(m) for m in inp.validation_warnings)
                   + "</pre>")
    return "\n".join(out)


def contents_html(tables: Sequence[Table], figures: Sequence[Path]) -> str:
    """Links to every table and figure on the page."""
    items = [f'<li><a href="#{esc(anchor(t.name))}">{esc(t.name)}</a>: {esc(t.title)}</li>'
             for t in tables]
    items += [f'<li><a href="#{esc(anchor("fig-" + p.stem))}">figure {esc(p.name)}</a></li>'
              for p in figures]
    return "<nav><ul>" + "".join(items) + "</ul></nav>"


def render_report(inp: ReportInputs) -> str:
    """The whole page as one HTML string."""
    title = f"{inp.experiment}: {inp.title}" if inp.title else inp.experiment
    summary = [("experiment", inp.experiment), ("title", inp.title or "n/a"),
               ("factor", inp.factor or "n/a"), ("analysis", inp.analysis or inp.experiment),
               ("records", records_text(inp)),
               ("tables / figures", f"{len(inp.tables)} / {len(inp.figures)}")]
    parts = ["<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
             '<meta name="viewport" content="width=device-width, initial-scale=1">',
             f"<title>{esc(title)} - MIRA report</title>", f"<style>{CSS}</style>", "</head>",
             "<body>", f"<h1>{esc(title)}</h1>",
             f'<p>MIRA campaign report of <code>{esc(inp.experiment)}</code>, written by '
             f"<code>mira report</code>; all tables and figures of <code>mira analyze "
             f"{esc(inp.experiment)}</code>.</p>", facts_html(summary),
             "<h2>Validation</h2>", validation_html(inp),
             "<h2>Contents</h2>", contents_html(inp.tables, inp.figures),
             "<h2>Tables</h2>", *(table_html(t) for t in inp.tables),
             "<h2>Figures</h2>", *(figure_html(p) for p in inp.figures),
             "<h2>Provenance</h2>", facts_html(provenance_rows(inp.records, inp.manifest_sha256)),
             "</body>", "</html>"]
    return "\n".join(parts) + "\n"
