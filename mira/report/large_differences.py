"""The rule that marks a paper-vs-ours row whose difference is large."""

from __future__ import annotations

import math

import pandas as pd

from mira.analysis.tables import Table

LARGE_SHARE = 0.25
"""A difference is large when |ours - paper| > LARGE_SHARE * max(|paper|, |ours|)."""

COMPARISON_COLUMNS = ("paper", "ours", "difference")
"""The columns that make a table a paper-vs-ours comparison."""

RULE_TEXT = (f"Cells marked large: |ours - paper| exceeds {LARGE_SHARE:.0%} of the larger of "
             "|paper| and |ours| (e.g. 70 vs 122 is large, 96 vs 123 is not); cells marked "
             "missing: this rerun has no value.")
"""The rule as printed on the page."""


def is_comparison(table: Table) -> bool:
    """True when the table has paper, ours and difference columns."""
    return all(c in table.frame.columns for c in COMPARISON_COLUMNS)


def _number(value: object) -> float:
    """The value as a float (NaN when it is not a number)."""
    try:
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return math.nan


def row_mark(paper: object, ours: object) -> str:
    """``"large"``, ``"missing"`` or ``""`` for one comparison row."""
    p, o = _number(paper), _number(ours)
    if math.isnan(o):
        return "missing"
    if math.isnan(p):
        return ""
    scale = max(abs(p), abs(o))
    return "large" if scale > 0 and abs(o - p) > LARGE_SHARE * scale else ""


def marks(frame: pd.DataFrame) -> list[str]:
    """The mark of each row of a comparison frame."""
    return [row_mark(p, o) for p, o in zip(frame["paper"], frame["ours"], strict=True)]
