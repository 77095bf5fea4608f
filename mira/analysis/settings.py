"""What every analysis is given beside the records (`Settings`: protocol constants, bootstrap,
record counting) and the two checks all of them share."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

import pandas as pd

from mira.analysis.tables import RecordCounter
from mira.errors import InputError
from mira.util.protocol import DEADLINE_S, PAR_FACTOR, RESAMPLES


@dataclass(frozen=True)
class Settings:
    """What an analysis needs beyond the records: protocol constants, bootstrap, counting."""

    deadline_s: float = DEADLINE_S
    par_factor: float = PAR_FACTOR
    protocol_k: int | None = None
    """Seeds per unit the protocol prescribed (Exp.9: 5), if known."""
    resamples: int = RESAMPLES
    seed: int = 0
    counter: RecordCounter = field(default_factory=RecordCounter)


def check_columns(records: pd.DataFrame, needed: Iterable[str]) -> None:
    """InputError naming the record columns the analysis needs but cannot find."""
    missing = [c for c in needed if c not in records.columns]
    if missing:
        raise InputError(f"records lack the columns the analysis needs: {', '.join(missing)}")


def ordered(names: Iterable[str], first: Iterable[str]) -> list[str]:
    """The distinct ``names``: those in ``first`` in its order, then the rest sorted."""
    names = set(names)
    lead = [n for n in first if n in names]
    return lead + sorted(names - set(lead))
