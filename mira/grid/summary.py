"""A short description of a map, for `mira maps info`."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from mira.grid.occupancy import OccupancyGrid


@dataclass(frozen=True)
class MapInfo:
    """Size, free space and 4-connected components of a grid."""

    name: str
    height: int
    width: int
    resolution: float | None
    free_cells: int
    free_fraction: float
    components: int
    largest_component_cells: int
    largest_component_fraction: float
    max_clearance: float
    digest: str

    def to_dict(self) -> dict:
        """Plain-JSON view."""
        return asdict(self)

    def to_text(self) -> str:
        """Human-readable lines."""
        res = f"{self.resolution} m/cell" if self.resolution else "not given"
        return "\n".join([
            f"map:         {self.name}",
            f"size:        {self.height} rows x {self.width} columns (resolution: {res})",
            f"free:        {self.free_cells} cells ({100 * self.free_fraction:.1f}%)",
            f"components:  {self.components} (4-connected); largest "
            f"{self.largest_component_cells} cells "
            f"({100 * self.largest_component_fraction:.1f}% of free)",
            f"clearance:   max {self.max_clearance:.2f} cells",
            f"sha256:      {self.digest}",
        ])


def map_info(grid: OccupancyGrid) -> MapInfo:
    """Summarise a grid."""
    largest = int(grid.largest_component_mask().sum())
    free = grid.free_count
    return MapInfo(
        name=grid.name,
        height=grid.height,
        width=grid.width,
        resolution=grid.resolution,
        free_cells=free,
        free_fraction=grid.free_fraction,
        components=grid.n_components,
        largest_component_cells=largest,
        largest_component_fraction=(largest / free) if free else 0.0,
        max_clearance=float(np.max(grid.clearance)) if free else 0.0,
        digest=grid.digest(),
    )
