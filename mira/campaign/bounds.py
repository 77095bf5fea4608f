"""The allowed range of every numeric field of a definition and every numeric `mira` option.

Each range has one home, `BOUNDS`: the definition checks (`mira.campaign.field_checks`, fields of
`experiments/*.yaml`) and the command line's option parsers (`mira.cli.common.bounded`) both
read it, and every message out of range names the range:

    experiments/x.yaml: protocol.deadline_s: must be a number in (0, 86,400], got -1
    experiments/x.yaml: conditions[2].node_ceiling: must be an integer in [1, 16,777,216]
        (limits.map_cells; raise it under `limits:` to allow more), got 0
    mira: error: --seed -1: must be an integer in [0, 9,223,372,036,854,775,807]

A bound has a hard range (what the files and records can store: seeds and ceilings are int64,
sizes, target counts and epochs int32) and may name a size-budget field (`Limits`) that lowers
its upper end; a definition raises that budget under `limits:`, a command with its own flag
(`--allow-large`) or not at all (`--targets`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Real
from typing import Any

from mira.campaign.spec import Limits
from mira.errors import InputError
from mira.util.numbers import is_int

INT64_MAX = 2**63 - 1
"""The largest integer a definition may hold: records and manifests store integers as int64."""
INT32_MAX = 2**31 - 1
"""The largest map side, target count, epoch count or leg index (int32 manifest columns)."""

DEADLINE_MAX_S = 86_400.0
"""The longest per-mission deadline, seconds (a day; the paper's is 60 s)."""
RESAMPLES_MAX = 1_000_000
"""The most bootstrap resamples (50x the paper's 20,000)."""
EPOCHS_MAX = 10_000
"""The most patrol epochs of a run key (Exp.2: 6)."""
PAR_FACTOR_MAX = 1_000.0
"""The largest PAR factor (PAR-2 is the paper's; PAR-10 is common elsewhere)."""


@dataclass(frozen=True)
class Bound:
    """The range of one numeric field or option: integers or (finite) numbers in
    [low, high], or (low, high] when `low_open`; `limit` names the `Limits` field that lowers
    `high` where a size budget applies."""

    kind: type
    """int (booleans and floats are not integers) or float (an int or a float, not a bool)."""
    low: float
    high: float
    low_open: bool = False
    limit: str | None = None
    """The Limits field that caps `high` (e.g. map_cells for a node ceiling), or None."""

    def high_for(self, limits: Limits | None) -> float:
        """The upper end under a size budget (None: the hard range only)."""
        if limits is None or self.limit is None:
            return self.high
        return min(self.high, getattr(limits, self.limit))

    def range_text(self, limits: Limits | None = None) -> str:
        """`[1, 16,777,216]`, `(0, 86,400]`."""
        return (f"{'(' if self.low_open else '['}{_num(self.low)}, "
                f"{_num(self.high_for(limits))}]")

    def describe(self, limits: Limits | None = None) -> str:
        """`an integer in [0, 9,223,372,036,854,775,807]`, `a number in (0, 86,400]`."""
        kind = "an integer" if self.kind is int else "a number"
        return f"{kind} in {self.range_text(limits)}"

    def accepts(self, value: Any, limits: Limits | None = None) -> bool:
        """True for a value of the bound's kind inside its range (NaN and inf never are)."""
        if self.kind is int:
            ok = is_int(value)
        else:
            ok = isinstance(value, Real) and not isinstance(value, bool) and (
                is_int(value) or math.isfinite(value))
        if not ok:
            return False
        # ints compare exactly with float ends (no conversion, no OverflowError)
        above_low = value > self.low if self.low_open else value >= self.low
        return bool(above_low and value <= self.high_for(limits))


def _num(x: float) -> str:
    """A range end: thousands separators for whole numbers, else the shortest float form."""
    if float(x).is_integer():
        return f"{int(x):,d}"
    return f"{x:g}"


SEED = Bound(int, 0, INT64_MAX)
"""A seed (planner, map, mission, bootstrap): records store it as int64."""
DEADLINE = Bound(float, 0, DEADLINE_MAX_S, low_open=True)
"""A per-mission deadline, seconds."""
MAP_SIDE = Bound(int, 1, INT32_MAX, limit="map_cells")
"""A map's height or width, cells (the cells budget bounds height x width too)."""
N_TARGETS = Bound(int, 1, INT32_MAX, limit="targets")
"""Inspection targets of one mission."""
NODE_CEILING = Bound(int, 1, INT64_MAX, limit="map_cells")
"""A resident-node ceiling: at most the cells a map may have."""
DISTANCE = Bound(float, 0, INT32_MAX, limit="map_cells")
"""A distance in cells (pose clearance, spacing): at most the longest side a map may have."""

BOUNDS: dict[str, Bound] = {
    # ---- definitions (experiments/*.yaml): the field path of the messages, [] for any item
    "limits.run_keys": Bound(int, 1, INT64_MAX),
    "limits.map_cells": Bound(int, 1, INT64_MAX),
    "limits.seeds": Bound(int, 1, INT64_MAX),
    "limits.targets": Bound(int, 1, INT32_MAX),
    "protocol.deadline_s": DEADLINE,
    "protocol.par_factor": Bound(float, 1, PAR_FACTOR_MAX),
    "protocol.seeds_per_unit": Bound(int, 1, INT64_MAX, limit="seeds"),
    "protocol.resamples": Bound(int, 1, RESAMPLES_MAX),
    "maps.size[]": MAP_SIDE,
    "maps.families.*.seeds[]": SEED,
    "maps.families.*.params.*": Bound(float, -INT64_MAX, INT64_MAX),  # a number: the family's
    # own checks (mira.grid, `mira maps families`) narrow it
    "missions.n_targets[]": N_TARGETS,
    "missions.per_map": Bound(int, 1, INT64_MAX, limit="run_keys"),
    "missions.seed_base": SEED,  # and seed_base + per_map - 1 within int64
    "missions.clearance": DISTANCE,
    "missions.min_separation": DISTANCE,
    "missions.buckets[]": SEED,  # scenarios (also missions.scenarios[].buckets[]); checked in
    "missions.per_bucket": Bound(int, 1, INT64_MAX),  # mira.campaign.scenario_plan
    "seeds": Bound(int, 1, INT64_MAX, limit="seeds"),  # a count, seeds 0 .. n-1 (also
    "seeds[]": SEED,  # conditions[].seeds); a list: at most limits.seeds of them
    "sequence.epochs": Bound(int, 1, EPOCHS_MAX),
    "conditions[].node_ceiling": NODE_CEILING,
    "conditions[].closure.before_leg": Bound(int, 1, INT32_MAX, limit="targets"),
    # ---- `mira` options (mira.cli.common.bounded), with the commands that take them; an
    # option applies a size budget only where its command says so (--targets: LIMITS)
    "--seed": SEED,  # plan, maps generate, missions generate, analyze, report
    "--ceiling": NODE_CEILING,  # plan (then: at most the map's free cells)
    "--deadline": DEADLINE,  # plan
    "--height": MAP_SIDE,  # maps generate (then: the map_cells budget, or --allow-large)
    "--width": MAP_SIDE,  # maps generate (then: the map_cells budget, or --allow-large)
    "--targets": N_TARGETS,  # missions generate
    "--clearance": DISTANCE,  # missions generate
    "--min-separation": DISTANCE,  # missions generate
    "--jobs": Bound(int, 1, INT64_MAX),  # run, paper (then capped: at most the CPUs
    # available and the runs pending, mira.run.backends)
    "--limit": Bound(int, 1, INT64_MAX),  # run
    "--resamples": Bound(int, 100, RESAMPLES_MAX),  # analyze, report (a percentile CI)
}
"""Every numeric field of a definition and numeric option of `mira`, by name."""


def bound(name: str) -> Bound:
    """The declared bound of a field path (`conditions[].node_ceiling`) or option (`--seed`)."""
    return BOUNDS[name]


def check_option(option: str, text: Any, limits: Limits | None = None) -> int | float:
    """Parse a command-line value of `option` (a string, or an already typed default) within
    its declared bound (under the size budget `limits`, if given); InputError
    `--seed -1: must be an integer in [0, ...]` otherwise."""
    b = BOUNDS[option]
    value = text
    if isinstance(text, str):
        value = _parse_number(text.strip(), b.kind)
    if value is None or not b.accepts(value, limits):
        shown = str(text)
        shown = shown if shown and shown.isprintable() and shown == shown.strip() \
            else repr(shown)
        shown = shown if len(shown) <= 40 else shown[:37] + "..."
        raise InputError(f"{option} {shown}: must be {b.describe(limits)}")
    return value


def _parse_number(text: str, kind: type) -> int | float | None:
    """The int or float a command-line string spells, or None."""
    try:
        return int(text) if kind is int else float(text)
    except ValueError:
        return None


def check_map_size(height: int, width: int, allow_large: bool = False,
                   limits: Limits | None = None) -> None:
    """A generated map's cells within the size budget (`limits.map_cells`) unless allowed."""
    from mira.campaign.spec import LIMITS

    cap = (limits or LIMITS).map_cells
    if height * width > cap and not allow_large:
        raise InputError(f"--height {height} --width {width}: {height * width:,d} cells is more "
                         f"than the limit of {cap:,d} (pass --allow-large)")
