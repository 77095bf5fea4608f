"""BESS-inspired development layouts: `regular`, `cross-zone`, `bottleneck`, `gate-closure`.

A battery energy storage plant is rows of container blocks separated by aisles, ringed by a
perimeter road. The three zoned layouts split the plant with a vertical wall at the middle
column and join the halves through openings. These layouts are deterministic [DC]: they accept
a seed (it names the map and is recorded) but draw nothing from it, so every seed of a layout
gives the same grid; vary the parameters, not the seed, to get different plants.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from mira.grid.generators import Built, check, too_small

#: Centre of each gate-closure opening as a fraction of the map height (top to bottom).
GATE_POSITIONS = {"gate-upper": 0.2, "pcs-aisle": 0.5, "gate-lower": 0.8}


def _spread(n: int, size: int, length: int, aisle: int, margin: int) -> list[int] | None:
    """Starts of n blocks spread evenly over `length`; None when they cannot fit.

    Gaps are `margin` at both ends and `aisle` between blocks, plus an even share of the slack.
    """
    slack = length - (2 * margin + n * size + (n - 1) * aisle)
    if slack < 0:
        return None
    extra = [slack * (k + 1) // (n + 1) - slack * k // (n + 1) for k in range(n + 1)]
    starts, pos = [], margin + extra[0]
    for k in range(n):
        starts.append(pos)
        pos += size + aisle + extra[k + 1]
    return starts


@dataclass(frozen=True)
class BlockPattern:
    """Shared checks and drawing for a rectangular pattern of container blocks."""

    FAMILY: ClassVar[str] = ""

    def _check_blocks(self) -> None:
        """Raise InputError unless every block field is a sensible integer."""
        for name in ("block_rows", "block_cols", "block_h", "block_w", "aisle", "margin"):
            v = getattr(self, name)
            least = 0 if name == "margin" else 1
            check(v >= least, self.FAMILY, name, f"an integer >= {least}", v)

    def _fits(self, height: int, width: int) -> bool:
        """True when the block pattern fits a zone of height x width."""
        p = self  # block fields are declared by the subclasses
        return (_spread(p.block_rows, p.block_h, height, p.aisle, p.margin) is not None
                and _spread(p.block_cols, p.block_w, width, p.aisle, p.margin) is not None)

    def _need(self) -> str:
        """Human-readable minimum zone size of the block pattern."""
        p = self
        h = 2 * p.margin + p.block_rows * p.block_h + (p.block_rows - 1) * p.aisle
        w = 2 * p.margin + p.block_cols * p.block_w + (p.block_cols - 1) * p.aisle
        return (f"{p.block_rows}x{p.block_cols} blocks of {p.block_h}x{p.block_w} with aisle "
                f"{p.aisle} and margin {p.margin} need a {h}x{w} zone")

    def draw(self, free: np.ndarray, cols: tuple[int, int]) -> None:
        """Block the pattern's containers inside the zone of columns [cols[0], cols[1])."""
        p = self
        rows = _spread(p.block_rows, p.block_h, free.shape[0], p.aisle, p.margin)
        cs = _spread(p.block_cols, p.block_w, cols[1] - cols[0], p.aisle, p.margin)
        assert rows is not None and cs is not None  # validated before building
        for r in rows:
            for c in cs:
                free[r:r + p.block_h, cols[0] + c:cols[0] + c + p.block_w] = False


def _wall(width: int, t: int) -> tuple[int, int]:
    """Column range [c0, c1) of a t-thick vertical wall at the middle of the map."""
    c0 = (width - t) // 2
    return c0, c0 + t


def _check_zones(p: BlockPattern, t: int, height: int, width: int) -> None:
    """Raise InputError unless both zones beside the middle wall hold the block pattern."""
    c0, c1 = _wall(width, t)
    if not (p._fits(height, c0) and p._fits(height, width - c1)):
        raise too_small(p.FAMILY, height, width, p._need() + " on each side of the wall")


def _check_openings(family: str, height: int, width: int,
                    spans: dict[str, tuple[int, int]]) -> None:
    """Raise InputError unless the openings lie inside the wall and are at least 1 apart."""
    ordered = sorted(spans.values())
    ok = ordered[0][0] >= 0 and ordered[-1][1] <= height
    ok = ok and all(b[0] > a[1] for a, b in zip(ordered, ordered[1:], strict=False))
    if not ok:
        raise too_small(family, height, width, "the wall openings overlap or leave the map")


def _zoned(p: BlockPattern, t: int, height: int, width: int,
           spans: dict[str, tuple[int, int]]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Two block zones split by a middle wall with the given openings; returns free, cells."""
    free = np.ones((height, width), dtype=bool)
    c0, c1 = _wall(width, t)
    free[:, c0:c1] = False
    p.draw(free, (0, c0))
    p.draw(free, (c1, width))
    cells = {}
    for name, (r0, r1) in spans.items():
        free[r0:r1, c0:c1] = True
        rr, cc = np.mgrid[r0:r1, c0:c1]
        cells[name] = np.stack([rr.ravel(), cc.ravel()], axis=1).astype(np.int64)
    return free, cells


# ------------------------------------------------------------------------ regular


@dataclass(frozen=True)
class RegularParams(BlockPattern):
    """Parameters of the `regular` layout (a plain grid of container blocks)."""

    FAMILY: ClassVar[str] = "regular"

    block_rows: int = 4
    """Number of block rows."""
    block_cols: int = 6
    """Number of block columns."""
    block_h: int = 10
    """Block height in cells."""
    block_w: int = 14
    """Block width in cells."""
    aisle: int = 4
    """Minimum aisle between blocks (spare space widens aisles and road evenly)."""
    margin: int = 6
    """Minimum perimeter road between the outermost blocks and the map border."""

    def validate(self, height: int, width: int) -> None:
        """Raise InputError for bad values or a map that cannot hold the blocks."""
        self._check_blocks()
        if not self._fits(height, width):
            raise too_small(self.FAMILY, height, width, self._need())


def build_regular(p: RegularParams, rng: np.random.Generator, height: int, width: int) -> Built:
    """Rows of container blocks spread evenly inside the perimeter road (seed unused)."""
    free = np.ones((height, width), dtype=bool)
    p.draw(free, (0, width))
    return Built(free)


# --------------------------------------------------------------------- cross-zone


@dataclass(frozen=True)
class CrossZoneParams(BlockPattern):
    """Parameters of the `cross-zone` layout (two block zones joined by several crossings)."""

    FAMILY: ClassVar[str] = "cross-zone"

    wall_thickness: int = 2
    """Thickness of the vertical wall at the middle column."""
    crossings: int = 3
    """Number of openings through the wall, centred at k/(crossings+1) of the height."""
    crossing_width: int = 5
    """Width of each opening in cells."""
    block_rows: int = 3
    """Block rows per zone."""
    block_cols: int = 2
    """Block columns per zone."""
    block_h: int = 14
    """Block height in cells."""
    block_w: int = 18
    """Block width in cells."""
    aisle: int = 5
    """Minimum aisle between blocks."""
    margin: int = 6
    """Minimum road between blocks and the map border or the wall."""

    def spans(self, height: int) -> dict[str, tuple[int, int]]:
        """Row range of each crossing, named crossing-1 (top) .. crossing-n."""
        n, w = self.crossings, self.crossing_width
        starts = [(k + 1) * height // (n + 1) - w // 2 for k in range(n)]
        return {f"crossing-{k + 1}": (s, s + w) for k, s in enumerate(starts)}

    def validate(self, height: int, width: int) -> None:
        """Raise InputError for bad values, overlapping crossings or blocks that do not fit."""
        f = self.FAMILY
        self._check_blocks()
        check(self.wall_thickness >= 1, f, "wall_thickness", "an integer >= 1",
              self.wall_thickness)
        check(self.crossings >= 1, f, "crossings", "an integer >= 1", self.crossings)
        check(self.crossing_width >= 1, f, "crossing_width", "an integer >= 1",
              self.crossing_width)
        _check_zones(self, self.wall_thickness, height, width)
        _check_openings(f, height, width, self.spans(height))


def build_cross_zone(p: CrossZoneParams, rng: np.random.Generator, height: int,
                     width: int) -> Built:
    """Two block zones split by a middle wall with evenly spread crossings (seed unused)."""
    free, _ = _zoned(p, p.wall_thickness, height, width, p.spans(height))
    return Built(free)


# --------------------------------------------------------------------- bottleneck


@dataclass(frozen=True)
class BottleneckParams(BlockPattern):
    """Parameters of the `bottleneck` layout (two halves joined by one narrow gap)."""

    FAMILY: ClassVar[str] = "bottleneck"

    wall_thickness: int = 2
    """Thickness of the vertical wall at the middle column."""
    gap_width: int = 10
    """Height of the single gap through the wall, centred vertically (the calibration knob).

    Calibrated from the spec's 4 (with 4 container rows): see the bottleneck note in README.
    """
    block_rows: int = 2
    """Container rows per half (calibrated from 4)."""
    block_cols: int = 2
    """Containers per row per half."""
    block_h: int = 10
    """Container height in cells."""
    block_w: int = 20
    """Container width in cells."""
    aisle: int = 6
    """Minimum aisle between containers."""
    margin: int = 6
    """Minimum road between containers and the map border or the wall."""

    def spans(self, height: int) -> dict[str, tuple[int, int]]:
        """Row range of the gap."""
        s = (height - self.gap_width) // 2
        return {"gap": (s, s + self.gap_width)}

    def validate(self, height: int, width: int) -> None:
        """Raise InputError for bad values or containers that do not fit."""
        f = self.FAMILY
        self._check_blocks()
        check(self.wall_thickness >= 1, f, "wall_thickness", "an integer >= 1",
              self.wall_thickness)
        check(1 <= self.gap_width < height, f, "gap_width",
              f"between 1 and the map height - 1 ({height - 1})", self.gap_width)
        _check_zones(self, self.wall_thickness, height, width)


def build_bottleneck(p: BottleneckParams, rng: np.random.Generator, height: int,
                     width: int) -> Built:
    """Two container halves split by a wall with one centred gap (seed unused)."""
    free, _ = _zoned(p, p.wall_thickness, height, width, p.spans(height))
    return Built(free)


# ------------------------------------------------------------------- gate-closure


@dataclass(frozen=True)
class GateClosureParams(BlockPattern):
    """Parameters of the `gate-closure` layout (two zones, three closable openings)."""

    FAMILY: ClassVar[str] = "gate-closure"

    wall_thickness: int = 2
    """Thickness of the vertical wall at the middle column."""
    gate_width: int = 4
    """Width of gate-upper (centred at 0.2 H) and gate-lower (centred at 0.8 H)."""
    pcs_width: int = 3
    """Width of the pcs-aisle opening (centred at 0.5 H)."""
    block_rows: int = 3
    """Equipment block rows per zone."""
    block_cols: int = 2
    """Equipment block columns per zone."""
    block_h: int = 14
    """Block height in cells."""
    block_w: int = 18
    """Block width in cells."""
    aisle: int = 5
    """Minimum aisle between blocks."""
    margin: int = 6
    """Minimum road between blocks and the map border or the wall."""

    def spans(self, height: int) -> dict[str, tuple[int, int]]:
        """Row range of each opening (gate-upper, pcs-aisle, gate-lower)."""
        out = {}
        for name, frac in GATE_POSITIONS.items():
            w = self.pcs_width if name == "pcs-aisle" else self.gate_width
            s = int(frac * height) - w // 2
            out[name] = (s, s + w)
        return out

    def validate(self, height: int, width: int) -> None:
        """Raise InputError for bad values, overlapping openings or blocks that do not fit."""
        f = self.FAMILY
        self._check_blocks()
        for name in ("wall_thickness", "gate_width", "pcs_width"):
            check(getattr(self, name) >= 1, f, name, "an integer >= 1", getattr(self, name))
        _check_zones(self, self.wall_thickness, height, width)
        _check_openings(f, height, width, self.spans(height))


def build_gate_closure(p: GateClosureParams, rng: np.random.Generator, height: int,
                       width: int) -> Built:
    """Two zones joined by gate-upper, pcs-aisle and gate-lower; each is a closure event."""
    free, cells = _zoned(p, p.wall_thickness, height, width, p.spans(height))
    return Built(free, {name: cells[name] for name in sorted(cells)})
