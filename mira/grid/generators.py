"""Seeded topology map families for the frozen holdout: `maze`, `rooms` and `random`.

Each family is a frozen parameter dataclass plus a `build_*(params, rng, height, width)`
function returning a `Built` (free mask and closure cells). The registry in
`mira.grid.families` seeds the RNG, validates sizes and keeps the largest 4-connected
component; the builders here only draw the layout. All of this is a design choice [DC]
(experiments.md section 0): the paper gives no generator details.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from scipy import ndimage

from mira.errors import InputError
from mira.grid.occupancy import FOUR_CONNECTED

#: Placement attempts per furniture block before the block is dropped.
FURNITURE_ATTEMPTS = 20
#: Door openings stay this many cells away from both ends of a shared wall (the corners).
DOOR_CORNER = 2
#: Upper bound on rectangles drawn by `random`, so the loop always terminates.
MAX_RECTANGLES = 100_000


@dataclass(frozen=True)
class Built:
    """What a family builder returns: the free mask and the cells each closure event blocks."""

    free: np.ndarray
    closures: dict[str, np.ndarray] = field(default_factory=dict)


def check(ok: bool, family: str, name: str, must: str, value: object) -> None:
    """Raise InputError naming the family parameter when `ok` is False (bad user value)."""
    if not ok:
        raise InputError(f"parameter '{name}' for family '{family}' must be {must}, got {value!r}")


def too_small(family: str, height: int, width: int, need: str) -> InputError:
    """An InputError saying the map size cannot hold the family's layout."""
    return InputError(f"map size {height}x{width} is too small for family '{family}': {need}")


def n_components(free: np.ndarray) -> int:
    """Number of 4-connected free components of a mask."""
    return int(ndimage.label(free, structure=FOUR_CONNECTED)[1])


# --------------------------------------------------------------------------- maze


@dataclass(frozen=True)
class MazeParams:
    """Parameters of the `maze` family (recursive backtracker on square macro cells)."""

    FAMILY: ClassVar[str] = "maze"

    cell_size: int = 16
    """Side of one macro cell in grid cells; the maze has H//cell_size x W//cell_size cells."""
    corridor_width: int = 6
    """Corridor width in cells; walls between corridors are cell_size - corridor_width thick."""

    def validate(self, height: int, width: int) -> None:
        """Raise InputError for out-of-range values or a map too small for 2x2 macro cells."""
        check(self.cell_size >= 2, self.FAMILY, "cell_size", "an integer >= 2", self.cell_size)
        check(1 <= self.corridor_width < self.cell_size, self.FAMILY, "corridor_width",
              f"between 1 and cell_size - 1 ({self.cell_size - 1})", self.corridor_width)
        if height // self.cell_size < 2 or width // self.cell_size < 2:
            need = f"needs at least 2x2 macro cells of {self.cell_size} cells"
            raise too_small(self.FAMILY, height, width, need)


def _backtracker_tree(rows: int, cols: int, rng: np.random.Generator) -> list[tuple[int, int]]:
    """Spanning-tree edges (flat cell ids) of a rows x cols lattice, iterative backtracker."""
    visited = np.zeros(rows * cols, dtype=bool)
    start = int(rng.integers(rows * cols))
    visited[start] = True
    stack, edges = [start], []
    while stack:
        cur = stack[-1]
        r, c = divmod(cur, cols)
        nbrs = [(r + dr) * cols + (c + dc) for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1))
                if 0 <= r + dr < rows and 0 <= c + dc < cols]
        options = [n for n in nbrs if not visited[n]]
        if not options:
            stack.pop()
            continue
        nxt = options[int(rng.integers(len(options)))]
        visited[nxt] = True
        edges.append((cur, nxt))
        stack.append(nxt)
    return edges


def build_maze(p: MazeParams, rng: np.random.Generator, height: int, width: int) -> Built:
    """Carve a perfect maze: centred corridors in each macro cell joined along a spanning tree."""
    cs, cw = p.cell_size, p.corridor_width
    rows, cols = height // cs, width // cs
    off = (cs - cw) // 2
    free = np.zeros((height, width), dtype=bool)
    for i in range(rows):
        for j in range(cols):
            free[i * cs + off:i * cs + off + cw, j * cs + off:j * cs + off + cw] = True
    for a, b in _backtracker_tree(rows, cols, rng):
        (ra, ca), (rb, cb) = divmod(min(a, b), cols), divmod(max(a, b), cols)
        free[ra * cs + off:rb * cs + off + cw, ca * cs + off:cb * cs + off + cw] = True
    return Built(free)


# -------------------------------------------------------------------------- rooms


@dataclass(frozen=True)
class RoomsParams:
    """Parameters of the `rooms` family (a grid of walled rooms joined by doors)."""

    FAMILY: ClassVar[str] = "rooms"

    room_rows: int = 3
    """Number of room rows filling the map height."""
    room_cols: int = 4
    """Number of room columns filling the map width."""
    wall_thickness: int = 2
    """Thickness of every wall in cells, the outer border walls included."""
    doors_min: int = 1
    """Fewest doors cut through each shared wall."""
    doors_max: int = 2
    """Most doors cut through each shared wall."""
    door_min: int = 4
    """Narrowest door width in cells."""
    door_max: int = 6
    """Widest door width in cells."""
    furniture: int = 3
    """Furniture blocks tried per room (a block that would seal a region is dropped)."""
    furniture_min: int = 3
    """Smallest furniture block side in cells."""
    furniture_max: int = 8
    """Largest furniture block side in cells."""
    door_clearance: int = 3
    """Free cells kept between any furniture block and any door opening (Chebyshev)."""

    def validate(self, height: int, width: int) -> None:
        """Raise InputError for inconsistent values or rooms too small for the doors."""
        f = self.FAMILY
        for name in ("room_rows", "room_cols", "wall_thickness", "doors_min", "door_min",
                     "furniture_min"):
            check(getattr(self, name) >= 1, f, name, "an integer >= 1", getattr(self, name))
        check(self.doors_max >= self.doors_min, f, "doors_max", f">= doors_min ({self.doors_min})",
              self.doors_max)
        check(self.door_max >= self.door_min, f, "door_max", f">= door_min ({self.door_min})",
              self.door_max)
        check(self.furniture >= 0, f, "furniture", "an integer >= 0", self.furniture)
        check(self.furniture_max >= self.furniture_min, f, "furniture_max",
              f">= furniture_min ({self.furniture_min})", self.furniture_max)
        check(self.door_clearance >= 0, f, "door_clearance", "an integer >= 0",
              self.door_clearance)
        span = min(_min_interior(height, self.room_rows, self.wall_thickness),
                   _min_interior(width, self.room_cols, self.wall_thickness))
        if (span - 2 * DOOR_CORNER) // self.doors_max < self.door_max + 1:
            need = (f"rooms of {span} cells cannot hold {self.doors_max} doors of width "
                    f"{self.door_max} per wall")
            raise too_small(f, height, width, need)


def _wall_starts(length: int, n: int, t: int) -> list[int]:
    """First cell of each of the n + 1 walls (t thick) that split `length` into n rooms."""
    return [(2 * k * (length - t) + n) // (2 * n) for k in range(n + 1)]


def _min_interior(length: int, n: int, t: int) -> int:
    """Smallest room interior along one axis (may be <= 0 when the map is too small)."""
    starts = _wall_starts(length, n, t)
    return min(b - (a + t) for a, b in zip(starts, starts[1:], strict=False))


def _cut_doors(free: np.ndarray, door: np.ndarray, p: RoomsParams, rng: np.random.Generator,
               span: tuple[int, int], cut: tuple[int, int], along_rows: bool) -> None:
    """Cut 1..doors_max doors through one shared wall; `span` runs along it, `cut` across it."""
    lo, hi = span[0] + DOOR_CORNER, span[1] - DOOR_CORNER
    n = int(rng.integers(p.doors_min, p.doors_max + 1))
    part = (hi - lo) // n
    for k in range(n):
        w = int(rng.integers(p.door_min, p.door_max + 1))
        s = lo + k * part + int(rng.integers(part - w))  # leaves >= 1 wall cell between doors
        sl = (slice(s, s + w), slice(*cut)) if along_rows else (slice(*cut), slice(s, s + w))
        free[sl] = True
        door[sl] = True


def _place_furniture(free: np.ndarray, forbidden: np.ndarray, p: RoomsParams,
                     rng: np.random.Generator, rows: tuple[int, int],
                     cols: tuple[int, int]) -> None:
    """Drop up to `furniture` blocks in one room, never near a door, never splitting F."""
    for _ in range(p.furniture):
        for _attempt in range(FURNITURE_ATTEMPTS):
            h, w = (int(v) for v in rng.integers(p.furniture_min, p.furniture_max + 1, size=2))
            if h > rows[1] - rows[0] or w > cols[1] - cols[0]:
                continue
            r = int(rng.integers(rows[0], rows[1] - h + 1))
            c = int(rng.integers(cols[0], cols[1] - w + 1))
            if forbidden[r:r + h, c:c + w].any():
                continue
            trial = free.copy()
            trial[r:r + h, c:c + w] = False
            if n_components(trial) == 1:
                free[:] = trial
                break


def build_rooms(p: RoomsParams, rng: np.random.Generator, height: int, width: int) -> Built:
    """Walled rooms on a room_rows x room_cols lattice, doors in every shared wall, furniture."""
    t = p.wall_thickness
    rs, cs = _wall_starts(height, p.room_rows, t), _wall_starts(width, p.room_cols, t)
    free = np.zeros((height, width), dtype=bool)
    door = np.zeros_like(free)
    for a, b in zip(rs, rs[1:], strict=False):
        for c0, c1 in zip(cs, cs[1:], strict=False):
            free[a + t:b, c0 + t:c1] = True
    for i in range(p.room_rows):
        for j in range(p.room_cols):
            rows, cols = (rs[i] + t, rs[i + 1]), (cs[j] + t, cs[j + 1])
            if j + 1 < p.room_cols:  # vertical wall to the right
                _cut_doors(free, door, p, rng, rows, (cs[j + 1], cs[j + 1] + t), True)
            if i + 1 < p.room_rows:  # horizontal wall below
                _cut_doors(free, door, p, rng, cols, (rs[i + 1], rs[i + 1] + t), False)
    g = p.door_clearance
    forbidden = ndimage.binary_dilation(door, np.ones((2 * g + 1, 2 * g + 1), bool)) if g else door
    for i in range(p.room_rows):
        for j in range(p.room_cols):
            _place_furniture(free, forbidden, p, rng, (rs[i] + t, rs[i + 1]),
                             (cs[j] + t, cs[j + 1]))
    return Built(free)


# ------------------------------------------------------------------------- random


@dataclass(frozen=True)
class RandomParams:
    """Parameters of the `random` family (uniformly placed axis-aligned rectangles)."""

    FAMILY: ClassVar[str] = "random"

    density: float = 0.20
    """Target occupied fraction: rectangles are added until at least this share is blocked."""
    side_min: int = 3
    """Smallest rectangle side in cells."""
    side_max: int = 12
    """Largest rectangle side in cells."""

    def validate(self, height: int, width: int) -> None:
        """Raise InputError for out-of-range values or rectangles larger than the map."""
        f = self.FAMILY
        check(0.0 <= self.density < 1.0, f, "density", "a number in [0, 1)", self.density)
        check(self.side_min >= 1, f, "side_min", "an integer >= 1", self.side_min)
        check(self.side_max >= self.side_min, f, "side_max", f">= side_min ({self.side_min})",
              self.side_max)
        if min(height, width) < self.side_max:
            raise too_small(f, height, width, f"rectangles up to {self.side_max} cells must fit")


def build_random(p: RandomParams, rng: np.random.Generator, height: int, width: int) -> Built:
    """Block random rectangles until the occupied fraction reaches `density` (bounded loop)."""
    free = np.ones((height, width), dtype=bool)
    target = p.density * height * width
    blocked = 0
    for _ in range(MAX_RECTANGLES):
        if blocked >= target:
            break
        h, w = (int(v) for v in rng.integers(p.side_min, p.side_max + 1, size=2))
        r, c = int(rng.integers(height - h + 1)), int(rng.integers(width - w + 1))
        blocked += int(free[r:r + h, c:c + w].sum())
        free[r:r + h, c:c + w] = False
    return Built(free)
