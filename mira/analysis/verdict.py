"""The reading of a pairwise contrast in words: one rule for every table that prints one.

A row is read from its Holm-adjusted p-value *and* its 95% CI, as the paper words its verdicts:

- ``favours X``: the adjusted p is below ``ALPHA`` and the CI excludes 0 (X is the method the
  CI's side favours);
- ``favourable estimate for X, not significant``: the CI excludes 0 but the adjusted p does
  not reach ``ALPHA``;
- ``no clear difference``: otherwise;
- ``not testable with N units`` / ``not testable with M maps``: fewer than ``MIN_UNITS`` units
  remain, or the test cannot reach p < ``ALPHA`` at all with the items it is exact over. The
  tests used here (the map-level sign-flip of Exp.9 and the Wilcoxon signed-rank of Exp.1-6)
  have an exact null over the 2^n sign vectors of their n items, so their smallest two-sided
  p is 2 / 2^n (``smallest_p``): n <= 5 cannot reach 0.05;
- ``not estimable``: testable, but the CI is undefined.

``verdict`` applies the rule; ``rule_note`` is the one-sentence statement of it printed under
every table with an ``interpretation`` column.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

ALPHA = 0.05
"""Significance level of the Holm-adjusted p-value."""

MIN_UNITS = 3
"""Fewer paired units than this: not testable."""

NO_CLEAR = "no clear difference"
NOT_ESTIMABLE = "not estimable"


@dataclass(frozen=True)
class ExactTest:
    """A two-sided test whose exact null is over the 2^n sign vectors of its n items."""

    name: str
    """How the rule note names it, e.g. ``"map-level sign-flip"``."""
    symbol: str
    """The count's symbol in the note (``M``, ``n``)."""
    item: str
    """The noun of one item, singular (``map``, ``mission``)."""


SIGN_FLIP = ExactTest("map-level sign-flip", "M", "map")
"""Exp.9 Table 4 and its reuses: exact over the maps with a defined effect."""

WILCOXON = ExactTest("Wilcoxon signed-rank", "n", "mission")
"""The development campaigns' pairwise tests: exact over the n paired missions."""


def smallest_p(n: int) -> float:
    """Smallest two-sided p of an exact sign test over n items: 2 / 2^n (1 when n = 0)."""
    return 1.0 if n <= 0 else min(1.0, 2.0 / 2.0 ** n)


def largest_untestable() -> int:
    """The largest n whose smallest p does not reach ``ALPHA`` (5 for 0.05)."""
    n = 0
    while smallest_p(n + 1) >= ALPHA:
        n += 1
    return n


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def verdict(low: float, high: float, p_adjusted: float, n_units: int, n_items: int,
            test: ExactTest, positive: str, negative: str, unit: str = "unit") -> str:
    """The interpretation of one contrast (the module docstring's rule).

    ``low``/``high``: the 95% CI of the effect; ``p_adjusted``: its Holm-adjusted p; ``n_units``:
    paired units; ``n_items``: the items the test is exact over (maps, missions); ``positive``
    / ``negative``: the method a CI above / below 0 favours; ``unit``: the unit's noun.
    """
    if n_units < MIN_UNITS:
        return f"not testable with {_count(n_units, unit)}"
    if smallest_p(n_items) >= ALPHA:
        return f"not testable with {_count(n_items, test.item)}"
    if not (math.isfinite(low) and math.isfinite(high)):
        return NOT_ESTIMABLE
    if low <= 0 <= high:
        return NO_CLEAR
    favoured = positive if low > 0 else negative
    if math.isfinite(p_adjusted) and p_adjusted < ALPHA:
        return f"favours {favoured}"
    return f"favourable estimate for {favoured}, not significant"


def rule_note(p_column: str, test: ExactTest, unit: str = "unit") -> str:
    """The one-sentence statement of the rule for a table (its p column and its test)."""
    k = largest_untestable()
    return (f"interpretation: 'favours X' when {p_column} (Holm-adjusted) < {ALPHA:g} and the "
            f"95% CI excludes 0; 'favourable estimate for X, not significant' when the CI "
            f"excludes 0 but {p_column} >= {ALPHA:g}; '{NO_CLEAR}' otherwise; 'not testable' "
            f"with fewer than {MIN_UNITS} {unit}s or when the exact two-sided {test.name} test "
            f"over {test.symbol} {test.item}s cannot reach p < {ALPHA:g} (its smallest p is "
            f"2/2^{test.symbol}, so {test.symbol} <= {k})")
