"""The dense reference of MIRA-PRM's adaptive k (spec section 6), for tests and figures.

Planners evaluate k only at their nodes (`sampler.MissionPriors.k_for`); this map of every cell
is what those pointwise values are checked against.
"""

from __future__ import annotations

import numpy as np

from mira.planners.mira_prm.config import MiraConfig


def k_field(g: np.ndarray, cfg: MiraConfig) -> np.ndarray:
    """k(x) per cell from the normalised geometry field: the paper's three bands."""
    hi, mid, base = cfg.k_bands()
    if not cfg.adaptive_k:
        return np.full(g.shape, base, dtype=np.int64)
    return np.where(g > 0.80, hi, np.where(g > 0.55, mid, base)).astype(np.int64)
