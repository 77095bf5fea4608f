"""The occupancy-grid type shared by every loader, generator, planner and the validator."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from scipy import ndimage

FOUR_CONNECTED = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], dtype=bool)


@dataclass(frozen=True, eq=False)
class OccupancyGrid:
    """A 2D occupancy grid: `free[r, c]` is True where the robot may be; row 0 is the top.

    `resolution` is metres per cell when known (ROS maps), else None. Cells outside the
    array count as obstacles everywhere in MIRA.
    """

    free: np.ndarray
    resolution: float | None = None
    name: str = ""
    meta: dict = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        arr = np.ascontiguousarray(np.asarray(self.free, dtype=bool))
        if arr.ndim != 2 or arr.shape[0] == 0 or arr.shape[1] == 0:
            raise ValueError(f"occupancy grid must be a non-empty 2D array, got shape {arr.shape}")
        arr.setflags(write=False)
        object.__setattr__(self, "free", arr)

    @property
    def height(self) -> int:
        """Number of rows."""
        return int(self.free.shape[0])

    @property
    def width(self) -> int:
        """Number of columns."""
        return int(self.free.shape[1])

    @property
    def shape(self) -> tuple[int, int]:
        """(height, width)."""
        return (self.height, self.width)

    @cached_property
    def free_count(self) -> int:
        """Number of free cells |F|."""
        return int(self.free.sum())

    @property
    def free_fraction(self) -> float:
        """|F| / (H W)."""
        return self.free_count / float(self.height * self.width)

    @cached_property
    def clearance(self) -> np.ndarray:
        """Euclidean distance (cells) from each free cell to the nearest obstacle or the border.

        Outside the map counts as obstacle, so the grid is padded by one blocked cell first.
        Obstacle cells have clearance 0.
        """
        padded = np.pad(self.free, 1, mode="constant", constant_values=False)
        edt = ndimage.distance_transform_edt(padded)[1:-1, 1:-1]
        edt = np.ascontiguousarray(edt, dtype=np.float64)
        edt.setflags(write=False)
        return edt

    @cached_property
    def components(self) -> tuple[np.ndarray, int]:
        """4-connected free components: (labels, count); label 0 marks obstacles.

        4-connectivity is what the no-corner-cutting collision model can traverse: a diagonal
        step is only free when both orthogonal neighbours are free.
        """
        labels, count = ndimage.label(self.free, structure=FOUR_CONNECTED)
        labels.setflags(write=False)
        return labels, int(count)

    @property
    def n_components(self) -> int:
        """Number of 4-connected free components."""
        return self.components[1]

    def component_of(self, r: int, c: int) -> int:
        """Component label of cell (r, c); 0 if blocked or out of bounds."""
        if not self.in_bounds(r, c):
            return 0
        return int(self.components[0][r, c])

    def largest_component_mask(self) -> np.ndarray:
        """Boolean mask of the largest 4-connected free component (ties: lowest label)."""
        labels, count = self.components
        if count == 0:
            return np.zeros_like(self.free)
        sizes = np.bincount(labels.ravel(), minlength=count + 1)
        sizes[0] = 0
        return labels == int(np.argmax(sizes))

    def in_bounds(self, r: int, c: int) -> bool:
        """True when (r, c) is a cell of the grid."""
        return 0 <= r < self.height and 0 <= c < self.width

    def is_free(self, r: int, c: int) -> bool:
        """True when (r, c) is in bounds and free."""
        return self.in_bounds(r, c) and bool(self.free[r, c])

    def digest(self) -> str:
        """SHA-256 of the shape and cells: identifies the grid's content, not its file."""
        return self._digest

    @cached_property
    def _digest(self) -> str:
        h = hashlib.sha256()
        h.update(f"{self.height}x{self.width}:".encode())
        h.update(np.packbits(self.free, axis=None).tobytes())
        return h.hexdigest()

    def with_blocked(self, cells: np.ndarray, name: str | None = None) -> OccupancyGrid:
        """A copy with the given (k, 2) cells turned into obstacles (a map update)."""
        free = self.free.copy()
        cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        if len(cells):
            free[cells[:, 0], cells[:, 1]] = False
        return OccupancyGrid(free, self.resolution, self.name if name is None else name,
                             dict(self.meta))
