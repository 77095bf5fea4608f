"""MIRA-PRM prior score fields and their PMF mixture (spec sections 3, 4 and 9).

Three non-negative fields on the free set F (zero off F): geometry g (traversable bands near
structure; with lam < 1 also boosted in narrow passages), mission flow f_m (the legs' guides,
blurred) and inspection f_i (clearance-adaptive support around the poses, kept out from behind
walls and softly suppressed where the mission flow is high). Each active field is normalised
to a PMF over F on its own, and the PMFs are mixed with renormalised weights plus an
eps-uniform floor.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from scipy import ndimage

from mira.grid.occupancy import FOUR_CONNECTED, OccupancyGrid
from mira.planners.mira_prm.guides import Guide, leg_counts

PRIOR_NAMES = ("geometry", "mission_flow", "inspection")
SQRT2 = math.sqrt(2.0)


@dataclass(frozen=True)
class PriorConfig:
    """Which priors are on, the mixture constants and the field constants (spec defaults)."""

    RANGES: ClassVar[dict] = {"eps": (0.0, 1.0), "weights": (0.0, 1.0), "lam": (0.0, 1.0)}
    """Declared ranges (mira.planners.parameters; unlisted fields: their type's range)."""

    geometry: bool = True
    mission_flow: bool = True
    inspection: bool = True
    eps: float = 0.15
    weights: tuple[float, float, float] = (0.24, 0.54, 0.22)  # (w_g, w_m, w_i)
    d0: float = 2.0
    sb: float = 1.5
    w_ref: float = 10.0
    w_min: float = 2.0
    lam: float = 1.0
    """Share of the band kept where nothing is narrow: g = b(C) (lam + (1 - lam) narrow).
    1.0 (the adopted reading, docs/fidelity.md F3): g is the clearance band itself, so the
    paper's "high- and intermediate-geometry bands" (k = 8 / 6) are the bands near structured
    obstacles; the spec's first reading, 0.25 (narrowness-weighted), stays reachable as an
    override (`priors.lam`)."""
    sigma_m: float = 2.0
    gamma_s: float = 0.7

    def active(self) -> dict[str, bool]:
        """The on/off flags keyed by prior name."""
        return dict(zip(PRIOR_NAMES, (self.geometry, self.mission_flow, self.inspection),
                        strict=True))

    def weight_map(self) -> dict[str, float]:
        """The raw weights keyed by prior name."""
        return dict(zip(PRIOR_NAMES, (float(w) for w in self.weights), strict=True))


@dataclass(frozen=True, eq=False)
class Priors:
    """The fields and the sampling PMF p of one mission (arrays are read-only)."""

    g: np.ndarray
    f_m: np.ndarray
    f_i: np.ndarray
    p: np.ndarray
    active_weights: dict[str, float] = field(default_factory=dict)
    masses: dict[str, float] = field(default_factory=dict)


# --- free-run width -------------------------------------------------------------------------


def _runs_along_axis1(mask: np.ndarray) -> np.ndarray:
    """Length of the run of True cells through each cell along axis 1 (0 where False)."""
    a, b = mask.shape
    padded = np.zeros((a, b + 1), dtype=bool)  # a False column separates the rows' runs
    padded[:, :b] = mask
    flat = padded.ravel()
    starts = flat.copy()
    starts[1:] &= ~flat[:-1]
    ids = np.cumsum(starts)
    ids[~flat] = 0
    counts = np.bincount(ids)
    counts[0] = 0
    return counts[ids].reshape(a, b + 1)[:, :b]


def _strided_runs(flat: np.ndarray, stride: int) -> np.ndarray:
    """Run lengths along `flat[i], flat[i + stride], ...` (a 1D bool array, False-padded).

    Laid out with rows of length `stride`, those chains are the columns, so this is a column
    run labelling of the reshaped array.
    """
    n = len(flat)
    rows = -(-n // stride)
    padded = np.zeros(rows * stride, dtype=bool)
    padded[:n] = flat
    grid = padded.reshape(rows, stride)
    return _runs_along_axis1(grid.T).T.ravel()[:n]


def _diagonal_runs(mask: np.ndarray, anti: bool) -> np.ndarray:
    """Run lengths (cells) along the main (r+1, c+1) or anti (r+1, c-1) diagonals.

    With one False column appended (width W+1), the diagonal successor of flat index i is
    i + W + 2 (main) or i + W (anti), and the padding column ends every diagonal at the edge.
    """
    h, w = mask.shape
    padded = np.zeros((h, w + 1), dtype=bool)
    padded[:, :w] = mask
    runs = _strided_runs(padded.ravel(), w if anti else w + 2)
    return runs.reshape(h, w + 1)[:, :w]


def free_run_width(free: np.ndarray) -> np.ndarray:
    """wid(x): min over row, column and both diagonals of the free run through x (diag x sqrt 2)."""
    free = np.asarray(free, dtype=bool)
    wid = np.minimum(_runs_along_axis1(free), _runs_along_axis1(free.T).T).astype(np.float64)
    for anti in (False, True):
        np.minimum(wid, SQRT2 * _diagonal_runs(free, anti), out=wid)
    wid[~free] = 0.0
    return wid


# --- fields ---------------------------------------------------------------------------------


def geometry_field(grid: OccupancyGrid, cfg: PriorConfig = PriorConfig()) -> np.ndarray:
    """Normalised geometry field g in [0, 1]: clearance band around d0 times a narrowness boost."""
    free = grid.free
    band = np.exp(-((grid.clearance - cfg.d0) ** 2) / (2.0 * cfg.sb**2))
    narrow = np.clip((cfg.w_ref - free_run_width(free)) / (cfg.w_ref - cfg.w_min), 0.0, 1.0)
    g = np.where(free, band * (cfg.lam + (1.0 - cfg.lam) * narrow), 0.0)
    top = g.max() if g.size else 0.0
    return g / top if top > 0 else g


def mission_flow_field(
    grid: OccupancyGrid, guides: Sequence[Guide], cfg: PriorConfig = PriorConfig()
) -> np.ndarray:
    """f_m: the per-cell count of legs whose rasterised guide passes there, blurred, masked to F."""
    count = leg_counts(guides, grid.free.shape)
    if not count.any():
        return count
    return np.where(grid.free, ndimage.gaussian_filter(count, cfg.sigma_m), 0.0)


def _pose_support(grid: OccupancyGrid, q: tuple[int, int], out: np.ndarray) -> None:
    """Add the kernel of pose q to `out` on the cells within 3 sigma_q in q's local component."""
    r, c = q
    sigma = float(np.clip(0.8 * grid.clearance[r, c], 2.0, 6.0))
    reach = 3.0 * sigma
    rad = int(math.floor(reach))
    r0, r1 = max(0, r - rad), min(grid.height, r + rad + 1)
    c0, c1 = max(0, c - rad), min(grid.width, c + rad + 1)
    dr = (np.arange(r0, r1) - r)[:, None].astype(np.float64)
    dc = (np.arange(c0, c1) - c)[None, :].astype(np.float64)
    d2 = dr**2 + dc**2
    window = grid.free[r0:r1, c0:c1] & (d2 <= reach**2)
    labels, _ = ndimage.label(window, structure=FOUR_CONNECTED)
    mine = labels == labels[r - r0, c - c0]
    out[r0:r1, c0:c1] += np.where(mine, np.exp(-d2 / (2.0 * sigma**2)), 0.0)


def inspection_field(
    grid: OccupancyGrid, poses: np.ndarray, f_m: np.ndarray, cfg: PriorConfig = PriorConfig(),
    flow_max: float | None = None,
) -> np.ndarray:
    """f_i: kernels around the unique free poses, suppressed by gamma_s * f_m / max f_m.

    `flow_max` replaces max f_m (the sampler's reading of it: the maximum on the guide cells).
    """
    out = np.zeros(grid.free.shape, dtype=np.float64)
    poses = np.asarray(poses, dtype=np.int64).reshape(-1, 2)
    for r, c in np.unique(poses, axis=0).tolist():
        if grid.is_free(r, c):
            _pose_support(grid, (r, c), out)
    top = float(np.max(f_m)) if np.size(f_m) else 0.0
    if flow_max is not None and top > 0:
        top = float(flow_max)
    if top > 0:
        out *= np.maximum(1.0 - cfg.gamma_s * (np.asarray(f_m) / top), 0.0)
    return out


# --- mixture --------------------------------------------------------------------------------


def mixture(
    grid: OccupancyGrid,
    fields: dict[str, np.ndarray],
    weights: dict[str, float],
    eps: float,
) -> tuple[np.ndarray, dict[str, float], dict[str, float]]:
    """p = eps/|F| + (1-eps) sum_k w_k PMF_F(field_k); zero-mass priors dropped, weights renormed.

    Returns (p, active_weights, masses): masses holds each active prior's PMF sum (1.0, or 0.0
    for a zero-mass prior that was dropped). With no usable prior p is uniform on F.
    """
    free = grid.free
    n_free = int(free.sum())
    if n_free == 0:
        raise ValueError("the grid has no free cell: no sampling PMF exists")
    pmfs: dict[str, np.ndarray] = {}
    masses: dict[str, float] = {}
    for name, values in fields.items():
        on_f = np.where(free, np.asarray(values, dtype=np.float64), 0.0)
        mass = float(on_f.sum())
        if mass > 0 and math.isfinite(mass) and weights.get(name, 0.0) > 0:
            pmfs[name] = on_f / mass
            masses[name] = float(pmfs[name].sum())
        else:
            masses[name] = 0.0
    uniform = np.where(free, 1.0 / n_free, 0.0)
    if not pmfs:
        return uniform, {}, masses
    total_w = sum(weights[name] for name in pmfs)
    active = {name: weights[name] / total_w for name in pmfs}
    mix = sum(w * pmfs[name] for name, w in active.items())
    p = eps * uniform + (1.0 - eps) * mix
    return p / p.sum(), active, masses


def build_priors(
    grid: OccupancyGrid,
    poses: np.ndarray,
    guides: Sequence[Guide],
    cfg: PriorConfig = PriorConfig(),
    flow_max: float | None = None,
) -> Priors:
    """All prior fields and the mixture PMF of one mission under the variant's config.

    This dense evaluation is the reference definition (tests, figures); planners sample
    through `sampler.MissionPriors`, which evaluates the same fields only where it draws.
    """
    on = cfg.active()
    zeros = np.zeros(grid.free.shape, dtype=np.float64)
    g = geometry_field(grid, cfg)
    f_m = mission_flow_field(grid, guides, cfg) if on["mission_flow"] else zeros
    f_i = (inspection_field(grid, poses, f_m, cfg, flow_max) if on["inspection"]
           else zeros.copy())
    by_name = {"geometry": g, "mission_flow": f_m, "inspection": f_i}
    fields = {name: by_name[name] for name in PRIOR_NAMES if on[name]}
    p, active, masses = mixture(grid, fields, cfg.weight_map(), cfg.eps)
    for arr in (g, f_m, f_i, p):
        arr.setflags(write=False)
    return Priors(g=g, f_m=f_m, f_i=f_i, p=p, active_weights=active, masses=masses)
