"""Occupancy grids: the grid type, file loaders and writers, procedural maps and missions."""

from mira.grid.occupancy import OccupancyGrid

__all__ = ["OccupancyGrid"]
