"""Ordered inspection missions: a deployment pose q0 on the border, then m targets by pattern.

Every pose is *eligible*: free, clearance >= `clearance`, outside `keep_out` and inside the
grid's largest 4-connected free component, so each leg is reachable under the
no-corner-cutting collision model. All poses are distinct and pairwise >= `min_separation`
apart (Euclidean, in cells, q0 included). Drawing keeps an "allowed" mask and removes a disk
after each pick, so it never loops: when no allowed cell is left for the next pose a
`MissionError` says which constraint ran out. The paper gives no generator details, so the
patterns below are design choices (spec `experiments.md`, section 0).
"""

from __future__ import annotations

import math
import re
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from numbers import Integral

import numpy as np

from mira.errors import InputError, MissionError
from mira.grid.occupancy import OccupancyGrid

PATTERNS: tuple[str, ...] = ("cross-zone", "distributed", "clustered", "random", "alternating")

MAX_CENTRE_TRIES = 20
"""Bound on the cluster centres (or centre pairs) tried by `clustered` and `alternating`."""

_INT_RE = re.compile(r"[+-]?[0-9]+")
_INT64_MAX = np.iinfo(np.int64).max


@dataclass(frozen=True)
class Mission:
    """An ordered inspection mission: `poses[0]` is q0, then the targets in visiting order."""

    poses: np.ndarray
    pattern: str
    seed: int

    def __post_init__(self) -> None:
        arr = np.array(self.poses, dtype=np.int64)
        if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < 1:
            raise ValueError(f"mission poses must have shape (n, 2) with n >= 1, got {arr.shape}")
        arr.setflags(write=False)
        object.__setattr__(self, "poses", arr)

    @property
    def n_targets(self) -> int:
        """Number of targets m (= number of legs), i.e. the poses after q0."""
        return int(self.poses.shape[0]) - 1

    def __eq__(self, other: object) -> bool:
        """Equal when pattern, seed and every pose agree (array-aware)."""
        if not isinstance(other, Mission):
            return NotImplemented
        return (self.pattern == other.pattern and self.seed == other.seed
                and np.array_equal(self.poses, other.poses))

    def __hash__(self) -> int:
        """Hash of the content, consistent with `__eq__`."""
        return hash((self.pattern, self.seed, self.poses.tobytes()))


# --------------------------------------------------------------------------------------------
# Drawing state
# --------------------------------------------------------------------------------------------


class _Drawer:
    """Mutable state while drawing one mission: RNG, eligible/allowed masks, poses so far."""

    def __init__(self, grid: OccupancyGrid, pattern: str, n_targets: int,
                 rng: np.random.Generator, eligible: np.ndarray, min_separation: float,
                 cluster_radius: float) -> None:
        self.grid = grid
        self.pattern = pattern
        self.m = n_targets
        self.rng = rng
        self.eligible = eligible
        self.sep = float(min_separation)
        self.radius = float(cluster_radius)
        rows, cols = np.indices(grid.shape, dtype=np.float64)
        self.rows, self.cols = rows, cols
        self.allowed = eligible.copy()
        self.dmin2 = np.full(grid.shape, np.inf)
        self.poses: list[tuple[int, int]] = []
        self.centres: list[tuple[int, int]] = []

    @property
    def map_name(self) -> str:
        """The grid's name for messages."""
        return self.grid.name or "<unnamed>"

    def d2(self, cell: tuple[int, int]) -> np.ndarray:
        """Squared Euclidean distance (cells) from `cell` to every cell of the grid."""
        return (self.rows - cell[0]) ** 2 + (self.cols - cell[1]) ** 2

    def disk(self, centre: tuple[int, int], radius: float) -> np.ndarray:
        """Mask of the cells within `radius` of `centre` (inclusive)."""
        return self.d2(centre) <= radius * radius

    def uniform(self, mask: np.ndarray) -> tuple[int, int] | None:
        """A cell drawn uniformly from `mask`, or None when the mask is empty."""
        cands = np.flatnonzero(mask)
        if cands.size == 0:
            return None
        idx = int(cands[self.rng.integers(cands.size)])
        r, c = divmod(idx, self.grid.width)
        return (r, c)

    def place(self, cell: tuple[int, int]) -> None:
        """Add a pose and remove the disk of radius < min_separation around it from `allowed`."""
        self.poses.append(cell)
        d2 = self.d2(cell)
        self.allowed &= d2 >= self.sep * self.sep
        self.allowed[cell] = False
        np.minimum(self.dmin2, d2, out=self.dmin2)

    def snapshot(self) -> tuple[np.ndarray, np.ndarray, int]:
        """State to roll back to before a retried attempt."""
        return self.allowed.copy(), self.dmin2.copy(), len(self.poses)

    def restore(self, snap: tuple[np.ndarray, np.ndarray, int]) -> None:
        """Roll back to a `snapshot` (drops the poses and centres placed since)."""
        allowed, dmin2, n = snap
        self.allowed, self.dmin2 = allowed.copy(), dmin2.copy()
        del self.poses[n:]
        self.centres.clear()

    def failure(self, k: int, where: str) -> str:
        """Message for 'no allowed cell for target k' with the region description `where`."""
        return (f"cannot place target {k} of {self.m} for pattern {self.pattern!r} on map "
                f"{self.map_name!r}: no eligible cell{where} at least {self.sep} cells from "
                f"the other poses")

    def target(self, k: int, region: np.ndarray | None = None, where: str = "") -> None:
        """Place target k uniformly among the allowed cells (inside `region` when given)."""
        cands = self.allowed if region is None else self.allowed & region
        cell = self.uniform(cands)
        if cell is None:
            raise MissionError(self.failure(k, where))
        self.place(cell)

    def farthest(self, k: int) -> None:
        """Place target k at the allowed cell farthest from all poses so far (ties: lowest)."""
        if not self.allowed.any():
            raise MissionError(self.failure(k, ""))
        score = np.where(self.allowed, self.dmin2, -1.0)
        r, c = divmod(int(np.argmax(score)), self.grid.width)
        self.place((r, c))


# --------------------------------------------------------------------------------------------
# q0 and the patterns
# --------------------------------------------------------------------------------------------


def _border_point(h: int, w: int, t: float) -> tuple[float, float]:
    """Point at arc length t along the border of cell centres, clockwise from (0, 0)."""
    a, b = float(w - 1), float(h - 1)
    if t < a:
        return (0.0, t)
    t -= a
    if t < b:
        return (t, a)
    t -= b
    if t < a:
        return (b, a - t)
    t -= a
    return (max(b - t, 0.0), 0.0)


def _place_q0(d: _Drawer, clearance: float) -> None:
    """q0 = the eligible cell nearest a uniform border point (Euclidean; ties: lowest index)."""
    grid = d.grid
    perimeter = 2.0 * ((grid.height - 1) + (grid.width - 1))
    y, x = _border_point(grid.height, grid.width, float(d.rng.uniform(0.0, perimeter)))
    cands = np.flatnonzero(d.eligible)
    if cands.size == 0:
        n_clear = int((grid.clearance >= clearance).sum())
        raise MissionError(
            f"cannot place q0 for pattern {d.pattern!r} on map {d.map_name!r}: no eligible cell "
            f"(free, clearance >= {clearance}, outside keep_out, in the largest 4-connected free "
            f"component); the {grid.height}x{grid.width} grid has {grid.free_count} free cells, "
            f"{n_clear} with clearance >= {clearance}")
    r, c = np.divmod(cands, grid.width)
    best = int(cands[np.argmin((r - y) ** 2 + (c - x) ** 2)])
    d.place(divmod(best, grid.width))


def _draw_random(d: _Drawer) -> None:
    """`random`: every target uniform over the allowed cells."""
    for k in range(1, d.m + 1):
        d.target(k)


def _draw_distributed(d: _Drawer) -> None:
    """`distributed`: first target uniform, then greedy farthest-point from all poses so far."""
    d.target(1)
    for k in range(2, d.m + 1):
        d.farthest(k)


def _draw_cross_zone(d: _Drawer) -> None:
    """`cross-zone`: alternate col < W/3 and col >= 2W/3, starting on the side opposite q0."""
    w = d.grid.width
    left = (d.cols < w / 3.0, f" in the left third (col < {w / 3.0:.1f})")
    right = (d.cols >= 2.0 * w / 3.0, f" in the right third (col >= {2.0 * w / 3.0:.1f})")
    sides = (right, left) if d.poses[0][1] < w / 2.0 else (left, right)
    for k in range(1, d.m + 1):
        region, where = sides[(k - 1) % 2]
        d.target(k, region, where)


def _with_retries(d: _Drawer, attempt: Callable[[], None], what: str) -> None:
    """Run `attempt` up to MAX_CENTRE_TRIES times, rolling back after each MissionError."""
    snap = d.snapshot()
    last = ""
    for _ in range(MAX_CENTRE_TRIES):
        try:
            attempt()
            return
        except MissionError as exc:
            last = str(exc)
            d.restore(snap)
    raise MissionError(f"{last} (tried {MAX_CENTRE_TRIES} {what})")


def _draw_clustered(d: _Drawer) -> None:
    """`clustered`: one centre uniform over eligible cells; targets uniform within the radius."""

    def attempt() -> None:
        centre = d.uniform(d.eligible)
        assert centre is not None  # q0 is eligible
        d.centres.append(centre)
        region = d.disk(centre, d.radius)
        where = f" within {d.radius} cells of the cluster centre {centre}"
        for k in range(1, d.m + 1):
            d.target(k, region, where)

    _with_retries(d, attempt, "cluster centres")


def _draw_alternating(d: _Drawer) -> None:
    """`alternating`: centres A, B >= 2*radius apart; targets alternate A, B, A, ... in disks."""

    def attempt() -> None:
        a = d.uniform(d.eligible)
        assert a is not None  # q0 is eligible
        far = d.eligible & (d.d2(a) >= (2.0 * d.radius) ** 2)
        b = d.uniform(far)
        if b is None:
            raise MissionError(
                f"cannot place cluster centre B for pattern {d.pattern!r} on map "
                f"{d.map_name!r}: no eligible cell at least {2.0 * d.radius} cells "
                f"(2 x cluster radius) from centre A {a}")
        d.centres.extend([a, b])
        regions = [(d.disk(a, d.radius), f" within {d.radius} cells of cluster centre A {a}"),
                   (d.disk(b, d.radius), f" within {d.radius} cells of cluster centre B {b}")]
        for k in range(1, d.m + 1):
            region, where = regions[(k - 1) % 2]
            d.target(k, region, where)

    _with_retries(d, attempt, "centre pairs")


_DRAWERS: dict[str, Callable[[_Drawer], None]] = {
    "cross-zone": _draw_cross_zone,
    "distributed": _draw_distributed,
    "clustered": _draw_clustered,
    "random": _draw_random,
    "alternating": _draw_alternating,
}


# --------------------------------------------------------------------------------------------
# Public API
# --------------------------------------------------------------------------------------------


def _keep_out_mask(grid: OccupancyGrid, keep_out: np.ndarray | None) -> np.ndarray:
    """Normalise `keep_out` (bool mask of the grid's shape, or (k, 2) cells) to a bool mask."""
    mask = np.zeros(grid.shape, dtype=bool)
    if keep_out is None:
        return mask
    arr = np.asarray(keep_out)
    if arr.dtype == bool and arr.shape == grid.shape:
        return arr.copy()
    if arr.size == 0:
        return mask
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.dtype.kind not in "iu":
        raise MissionError(f"keep_out must be a bool mask of shape {grid.shape} or (k, 2) "
                           f"integer cells, got dtype {arr.dtype} shape {arr.shape}")
    r, c = arr[:, 0].astype(np.int64), arr[:, 1].astype(np.int64)
    inside = (r >= 0) & (r < grid.height) & (c >= 0) & (c < grid.width)
    if not inside.all():
        bad = arr[int(np.argmin(inside))]
        raise MissionError(f"keep_out cell ({bad[0]},{bad[1]}) is outside the "
                           f"{grid.height}x{grid.width} grid")
    mask[r, c] = True
    return mask


def _check_options(pattern: str, n_targets: int, seed: int, clearance: float,
                   min_separation: float, cluster_radius: float) -> None:
    """Reject an unknown pattern, a bad target count or seed, and non-finite options."""
    if pattern not in PATTERNS:
        raise MissionError(f"unknown mission pattern {pattern!r}; choose one of: "
                           f"{', '.join(PATTERNS)}")
    if isinstance(n_targets, bool) or not isinstance(n_targets, Integral) or n_targets < 1:
        raise MissionError(f"n_targets must be an integer >= 1, got {n_targets!r} "
                           f"(pattern {pattern!r})")
    if isinstance(seed, bool) or not isinstance(seed, Integral) or seed < 0:
        raise MissionError(f"mission seed must be a non-negative integer, got {seed!r}")
    if not math.isfinite(clearance):
        raise MissionError(f"clearance must be finite, got {clearance!r}")
    if not (math.isfinite(min_separation) and min_separation >= 0):
        raise MissionError(f"min_separation must be finite and >= 0, got {min_separation!r}")
    if not (math.isfinite(cluster_radius) and cluster_radius > 0):
        raise MissionError(f"cluster_radius must be finite and > 0, got {cluster_radius!r}")


def mission_rng(pattern: str, seed: int) -> np.random.Generator:
    """The mission RNG: SeedSequence([seed, crc32(pattern)]) so patterns draw independently."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), zlib.crc32(pattern.encode())]))


def eligible_mask(grid: OccupancyGrid, clearance: float = 1.5,
                  keep_out: np.ndarray | None = None) -> np.ndarray:
    """Cells a pose may use: free, clearance >= `clearance`, not kept out, largest component."""
    return (grid.free & (grid.clearance >= clearance) & ~_keep_out_mask(grid, keep_out)
            & grid.largest_component_mask())


def _draw(grid: OccupancyGrid, pattern: str, n_targets: int, seed: int, *,
          clearance: float = 1.5, min_separation: float = 6.0, cluster_radius: float = 20.0,
          keep_out: np.ndarray | None = None) -> tuple[np.ndarray, list[tuple[int, int]]]:
    """Draw the poses and return them with the cluster centres used (tests inspect these)."""
    _check_options(pattern, n_targets, seed, clearance, min_separation, cluster_radius)
    eligible = eligible_mask(grid, clearance, keep_out)
    d = _Drawer(grid, pattern, int(n_targets), mission_rng(pattern, seed), eligible,
                min_separation, cluster_radius)
    _place_q0(d, clearance)
    _DRAWERS[pattern](d)
    return np.array(d.poses, dtype=np.int64).reshape(-1, 2), list(d.centres)


def generate_mission(grid: OccupancyGrid, pattern: str, n_targets: int, seed: int, *,
                     clearance: float = 1.5, min_separation: float = 6.0,
                     cluster_radius: float = 20.0, keep_out: np.ndarray | None = None) -> Mission:
    """Draw a reproducible mission (q0 + `n_targets` targets) on `grid` by `pattern`.

    q0 is the eligible cell nearest a point drawn uniformly (by arc length) on the border of
    the map. Patterns: `random` = each target uniform over the allowed cells; `distributed` =
    first target uniform, then greedy farthest-point from all poses so far (q0 included, ties
    lowest row-major index); `clustered` = one centre uniform over the eligible cells, every
    target uniform within `cluster_radius` of it (up to MAX_CENTRE_TRIES centres);
    `cross-zone` = targets alternate between col < W/3 and col >= 2W/3, starting on the side
    opposite q0 (q0 in the left half -> first target right); `alternating` = two centres at
    least 2*`cluster_radius` apart, targets alternate between their disks A, B, A, ... (up to
    MAX_CENTRE_TRIES centre pairs). `keep_out` is a bool mask of the grid's shape or (k, 2)
    cells. The same grid content, arguments and seed always give the same poses; when a
    constraint runs out a MissionError names the pattern, target, map and constraint.
    """
    poses, _ = _draw(grid, pattern, n_targets, seed, clearance=clearance,
                     min_separation=min_separation, cluster_radius=cluster_radius,
                     keep_out=keep_out)
    return Mission(poses=poses, pattern=pattern, seed=int(seed))


def _parse_item(item: str, index: int, source: str) -> tuple[int, int]:
    """Parse one 'row,col' item (1-based `index` for messages)."""
    parts = [p.strip() for p in item.split(",")]
    if len(parts) != 2 or not all(_INT_RE.fullmatch(p) for p in parts):
        raise InputError(f"{source}: item {index} {item.strip()!r} is not 'row,col' with "
                         f"integer row and col")
    r, c = int(parts[0]), int(parts[1])
    if abs(r) > _INT64_MAX or abs(c) > _INT64_MAX:
        raise InputError(f"{source}: item {index} {item.strip()!r} is out of the integer range")
    return r, c


def parse_poses(text: str, source: str = "--poses") -> np.ndarray:
    """Parse 'r,c;r,c;...' (whitespace and one trailing ';' allowed) into (n, 2) int64 poses."""
    items = text.split(";")
    if len(items) > 1 and items[-1].strip() == "":
        items = items[:-1]
    if len(items) == 1 and items[0].strip() == "":
        raise InputError(f"{source}: empty pose list; expected 'row,col;row,col;...'")
    poses = [_parse_item(item, i, source) for i, item in enumerate(items, start=1)]
    return np.array(poses, dtype=np.int64).reshape(-1, 2)


def format_poses(poses: np.ndarray) -> str:
    """Format (n, 2) poses as 'r,c;r,c;...', the inverse of `parse_poses`."""
    arr = np.asarray(poses)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"poses must have shape (n, 2), got {arr.shape}")
    return ";".join(f"{int(r)},{int(c)}" for r, c in arr)


def _pose_label(i: int, cell: tuple[int, int]) -> str:
    """'pose i at (r,c)', marking pose 0 as q0."""
    name = "pose 0 (q0)" if i == 0 else f"pose {i}"
    return f"{name} at ({cell[0]},{cell[1]})"


def check_in_bounds(grid: OccupancyGrid, poses: np.ndarray, source: str = "--poses") -> None:
    """Raise InputError naming the first pose outside the grid (obstacles allowed: drawing)."""
    for k, (r, c) in enumerate(np.asarray(poses).tolist()):
        if not grid.in_bounds(int(r), int(c)):
            raise InputError(f"{source}: pose {k} at ({r},{c}) is outside the "
                             f"{grid.height}x{grid.width} grid")


def check_poses(grid: OccupancyGrid, poses: np.ndarray, source: str = "--poses") -> None:
    """Raise InputError unless the poses are >= 2 in-bounds free cells, each leg connected."""
    arr = np.asarray(poses)
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.dtype.kind not in "iu":
        raise InputError(f"{source}: poses must be (n, 2) integer cells, got dtype {arr.dtype} "
                         f"shape {arr.shape}")
    if arr.shape[0] < 2:
        raise InputError(f"{source}: a mission needs at least 2 poses (q0 and one target), "
                         f"got {arr.shape[0]}")
    prev: tuple[int, int] | None = None
    for i, (r, c) in enumerate(arr.tolist()):
        label = _pose_label(i, (r, c))
        if not grid.in_bounds(r, c):
            raise InputError(f"{source}: {label} is outside the {grid.height}x{grid.width} grid "
                             f"(rows 0..{grid.height - 1}, cols 0..{grid.width - 1})")
        if not grid.free[r, c]:
            raise InputError(f"{source}: {label} is in an obstacle")
        if prev is not None and grid.component_of(r, c) != grid.component_of(*prev):
            raise InputError(f"{source}: {label} is not reachable from "
                             f"{_pose_label(i - 1, prev)} (different 4-connected free "
                             f"components)")
        prev = (r, c)
