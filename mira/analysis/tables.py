"""Analysis tables: a pandas frame with a title and notes, rendered as .md, .csv, .tex and text.

Every file is written atomically (``mira.util.atomic``). Cells are formatted per column (a Python
format spec, e.g. ``".2f"``); NaN and None render as ``n/a``. The CSV keeps the raw values
(floats to 10 significant digits) and no notes; the Markdown, LaTeX and text forms carry the
title and the notes (among them the records-used line).

Machine load: the records-used line of a table (``Coverage.note``) carries the load check of
the records the table used (``stats.load_check``); a table that reports times (``reports_times``)
and whose check is flagged gets the load note as its last note, in every rendered form and in
the report. The threshold is ``stats.LOAD_WAIT_MAX`` (``stats.LOAD_PER_CPU_MAX`` for records
without a CPU wait share).
"""

from __future__ import annotations

import math
import re
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from mira.analysis.stats import LoadCheck, load_check
from mira.util.atomic import write_text_atomic

MISSING = "n/a"
"""How a NaN / None cell renders in .md, .tex and text."""

DEFAULT_FORMAT = ".4g"
"""Format spec of a float column without one of its own."""

CSV_FLOAT_FORMAT = "%.10g"
"""Float format of the CSV form (deterministic, platform-independent)."""

EXTENSIONS = (".md", ".csv", ".tex")
"""The files written per table."""

Selector = Callable[[pd.DataFrame], pd.DataFrame]


TIME_WORDS = re.compile(r"time|par-?2", re.IGNORECASE)
"""What marks a table as reporting times: a column name or a text cell naming a time
(``wall_time_s``, ``time_s``, ``common-success time (%)``, ``event time (s)``) or PAR-2."""


@dataclass(frozen=True)
class Table:
    """A named result table: its frame, a one-line title and notes (records used first).

    A table that reports times gets the load note of its records (``CoverageNote``) appended
    when their load check is flagged."""

    name: str
    title: str
    frame: pd.DataFrame
    notes: tuple[str, ...] = ()
    formats: Mapping[str, str] = field(default_factory=dict)
    """Column -> format spec for floats in the rendered (non-CSV) forms."""

    def __post_init__(self) -> None:
        note = load_note(self)
        if note is not None and note not in self.notes:
            object.__setattr__(self, "notes", (*self.notes, note))


def reports_times(table: Table) -> bool:
    """True when a column name or a text cell of the table names a time or PAR-2."""
    frame = table.frame
    if any(TIME_WORDS.search(str(c)) for c in frame.columns):
        return True
    for col in frame.columns:
        values = frame[col]
        texts = pd.api.types.is_object_dtype(values) or pd.api.types.is_string_dtype(values)
        if texts and any(isinstance(v, str) and TIME_WORDS.search(v) for v in values):
            return True
    return False


def load_note(table: Table) -> str | None:
    """The load note a table gets: its records' flagged load check, when it reports times."""
    checks = [n.load for n in table.notes if isinstance(n, CoverageNote) and n.load is not None]
    flagged = [c for c in checks if c.flagged]
    if not flagged or not reports_times(table):
        return None
    return flagged[0].note()


class CoverageNote(str):
    """The records-used line, carrying the load check of those records (``load``)."""

    load: LoadCheck | None

    def __new__(cls, text: str, load: LoadCheck | None = None) -> CoverageNote:
        note = super().__new__(cls, text)
        note.load = load
        return note


# ------------------------------------------------------------------------------- record counts


@dataclass(frozen=True)
class Coverage:
    """Records a table used against those expected for it (None when not known)."""

    used: int
    expected: int | None = None
    overall: tuple[int, int] | None = None
    """(present, expected) over the whole experiment, when only that is known."""
    experiment: int | None = None
    """Expected records of the whole experiment, when the table selects a part of them."""
    load: LoadCheck | None = None
    """The machine load behind the records used (``stats.load_check``), when known."""

    @property
    def complete(self) -> bool:
        """False when fewer records were used than expected."""
        if self.expected is not None:
            return self.used >= self.expected
        return self.overall is None or self.overall[0] >= self.overall[1]

    def note(self) -> str:
        """The records-used line of a table."""
        text = f"records used: {self.used}"
        if self.expected is not None:
            text += f" of {self.expected} expected"
            if self.experiment is not None and self.experiment > self.expected:
                text += (f" (this table's selection; the experiment's other "
                         f"{self.experiment - self.expected} expected records are outside it)")
        elif self.overall is not None:
            text += f" (the experiment has {self.overall[0]} of {self.overall[1]} expected)"
        text += "" if self.complete else " - INCOMPLETE: results cover only these"
        return CoverageNote(text, self.load)


@dataclass(frozen=True)
class RecordCounter:
    """Counts records against the expected run keys, for the subset each table selects."""

    expected: pd.DataFrame | None = None
    """Expected run keys with their identifying columns (condition, algorithm, ...)."""
    present: int = 0
    """Expected run keys present among the records."""

    def coverage(self, used: pd.DataFrame, select: Selector | None = None) -> Coverage:
        """Coverage of a table that used ``used``, chosen from the records by ``select``, with
        the load check of ``used``."""
        load = load_check(used)
        if self.expected is None:
            return Coverage(len(used), load=load)
        total = (self.present, len(self.expected))
        if select is None:
            return Coverage(len(used), len(self.expected), load=load)
        try:
            return Coverage(len(used), len(select(self.expected)),
                            experiment=len(self.expected), load=load)
        except KeyError:
            return Coverage(len(used), overall=total, load=load)


# ------------------------------------------------------------------------------- formatting


def _is_missing(value: object) -> bool:
    """True for None, NaN and pandas NA."""
    if value is None or value is pd.NA:
        return True
    return isinstance(value, float | np.floating) and math.isnan(value)


def format_cell(value: object, spec: str | None = None) -> str:
    """One cell as text: floats by ``spec`` (default ``DEFAULT_FORMAT``), missing as n/a."""
    if _is_missing(value):
        return MISSING
    if isinstance(value, bool | np.bool_):
        return str(bool(value))
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        return format(float(value), spec or DEFAULT_FORMAT)
    return str(value)


def formatted(table: Table) -> list[list[str]]:
    """The table's rows as formatted text cells."""
    cols = list(table.frame.columns)
    return [[format_cell(v, table.formats.get(c)) for c, v in zip(cols, row, strict=True)]
            for row in table.frame.itertuples(index=False, name=None)]


def _numeric(frame: pd.DataFrame) -> list[bool]:
    """Per column: True when it holds numbers (right-aligned)."""
    return [pd.api.types.is_numeric_dtype(frame[c]) and not pd.api.types.is_bool_dtype(frame[c])
            for c in frame.columns]


# ------------------------------------------------------------------------------- renderers


def _md_cell(text: str) -> str:
    return text.replace("|", "\\|")


def to_markdown(table: Table) -> str:
    """GitHub-flavoured Markdown: title, pipe table, then the notes as a list."""
    cols = [str(c) for c in table.frame.columns]
    align = ["---:" if n else "---" for n in _numeric(table.frame)]
    lines = [f"### {table.name}: {table.title}", "",
             "| " + " | ".join(map(_md_cell, cols)) + " |", "| " + " | ".join(align) + " |"]
    lines += ["| " + " | ".join(map(_md_cell, row)) + " |" for row in formatted(table)]
    if table.notes:
        lines += ["", *(f"- {_md_cell(n)}" for n in table.notes)]
    return "\n".join(lines) + "\n"


_TEX_ESCAPES = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#",
                "_": r"\_", "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}",
                "^": r"\textasciicircum{}"}


def tex_escape(text: str) -> str:
    """Text with LaTeX special characters escaped."""
    return "".join(_TEX_ESCAPES.get(ch, ch) for ch in text)


def to_latex(table: Table) -> str:
    """A LaTeX ``table`` float: booktabs-free tabular, caption = title, notes below."""
    spec = "".join("r" if n else "l" for n in _numeric(table.frame))
    head = " & ".join(tex_escape(str(c)) for c in table.frame.columns)
    body = [" & ".join(tex_escape(x) for x in row) + r" \\" for row in formatted(table)]
    lines = [r"\begin{table}[t]", r"\centering", r"\small",
             rf"\caption{{{tex_escape(table.title)}}}", rf"\label{{tab:{table.name}}}",
             rf"\begin{{tabular}}{{@{{}}{spec}@{{}}}}", r"\hline", head + r" \\", r"\hline",
             *body, r"\hline", r"\end{tabular}"]
    if table.notes:
        notes = r" \\ ".join(tex_escape(n) for n in table.notes)
        lines += [r"\par\smallskip", rf"{{\footnotesize {notes}\par}}"]
    lines.append(r"\end{table}")
    return "\n".join(lines) + "\n"


def to_csv(table: Table) -> str:
    """The raw frame as CSV (no index, ``\\n`` line ends, fixed float format)."""
    return table.frame.to_csv(index=False, float_format=CSV_FLOAT_FORMAT, lineterminator="\n")


def _plain_text(table: Table) -> str:
    cols = [str(c) for c in table.frame.columns]
    rows = formatted(table)
    widths = [max([len(c), *(len(r[i]) for r in rows)]) for i, c in enumerate(cols)]
    numeric = _numeric(table.frame)

    def line(cells: Sequence[str]) -> str:
        return "  ".join(c.rjust(w) if n else c.ljust(w)
                         for c, w, n in zip(cells, widths, numeric, strict=True)).rstrip()

    title = f"{table.name}: {table.title}"
    out = [title, "=" * len(title), line(cols), line(["-" * w for w in widths])]
    out += [line(r) for r in rows]
    out += [f"  note: {n}" for n in table.notes]
    return "\n".join(out) + "\n"


def _rich_text(table: Table) -> str:
    """The table drawn by `rich` (box lines, ANSI styles) for a terminal of today's width."""
    import io
    import shutil

    from rich import box
    from rich.console import Console
    from rich.measure import Measurement
    from rich.table import Table as RichTable
    from rich.text import Text

    grid = RichTable(header_style="bold", box=box.SIMPLE_HEAD, pad_edge=False)
    for col, num in zip(table.frame.columns, _numeric(table.frame), strict=True):
        grid.add_column(str(col), justify="right" if num else "left", no_wrap=True)
    for row in formatted(table):
        grid.add_row(*(Text(cell) for cell in row))
    buf = io.StringIO()
    console = Console(file=buf, force_terminal=True, width=shutil.get_terminal_size().columns,
                      highlight=False)
    # never crop or wrap a cell: a table wider than the terminal is drawn at its full width
    # (the terminal wraps its lines, as it does the plain text's)
    wide = Measurement.get(console, console.options.update_width(10_000), grid).maximum
    console.width = max(console.width, wide)
    console.print(Text(f"{table.name}: {table.title}", style="bold"))
    console.print(grid)
    for note in table.notes:
        console.print(Text(f"  note: {note}", style="dim"))
    return buf.getvalue()


def to_text(table: Table, rich: bool | None = None) -> str:
    """Terminal text: title, aligned columns, notes. `rich`: a `rich` table with box lines and
    styles instead (None: when stdout is a terminal); plain text otherwise, for logs and
    parsers."""
    if rich is None:
        rich = bool(getattr(sys.stdout, "isatty", lambda: False)())
    return _rich_text(table) if rich else _plain_text(table)


RENDERERS: dict[str, Callable[[Table], str]] = {".md": to_markdown, ".csv": to_csv,
                                                ".tex": to_latex}


def write_table(table: Table, directory: str | Path) -> list[Path]:
    """Write ``<name>.md``, ``.csv`` and ``.tex`` into ``directory`` (atomically); the paths."""
    paths = []
    for ext in EXTENSIONS:
        path = Path(directory) / f"{table.name}{ext}"
        write_text_atomic(path, RENDERERS[ext](table))
        paths.append(path)
    return paths
