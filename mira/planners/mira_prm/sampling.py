"""Roadmap population for MIRA-PRM: weighted sampling without replacement and adaptive k."""

from __future__ import annotations

import numpy as np

from mira.grid.occupancy import OccupancyGrid
from mira.planners.mira_prm.config import MiraConfig


def k_field(g: np.ndarray, cfg: MiraConfig) -> np.ndarray:
    """k(x) per cell from the normalised geometry field: the paper's three bands."""
    hi, mid, base = cfg.k_bands()
    if not cfg.adaptive_k:
        return np.full(g.shape, base, dtype=np.int64)
    return np.where(g > 0.80, hi, np.where(g > 0.55, mid, base)).astype(np.int64)


def sample_weighted(grid: OccupancyGrid, p: np.ndarray, reserved: np.ndarray, count: int,
                    rng: np.random.Generator, region: np.ndarray | None = None) -> np.ndarray:
    """`count` distinct cells drawn without replacement from p restricted to F minus reserved."""
    if count <= 0:
        return np.empty((0, 2), dtype=np.int64)
    w = p.copy()
    if region is not None:
        w = np.where(region, w, 0.0)
    w[reserved[:, 0], reserved[:, 1]] = 0.0
    flat = np.flatnonzero(w.ravel() > 0)
    if len(flat) == 0:
        return np.empty((0, 2), dtype=np.int64)
    weights = w.ravel()[flat]
    count = min(count, len(flat))
    pick = rng.choice(flat, size=count, replace=False, p=weights / weights.sum())
    return np.column_stack(np.unravel_index(pick, grid.shape)).astype(np.int64)
