"""MIRA-PRM's sampling PMF as an exact sampler whose cost follows the samples, not the map.

The mixture p = eps U_F + (1 - eps) sum_k w_k PMF_F(field_k) (spec section 4) is sampled by
first choosing a component and then drawing from that field's PMF exactly (`flow.draw`), so no
field is ever evaluated on the whole grid. Drawing without replacement redraws taken cells,
which is successive sampling: the distribution of numpy's `choice(replace=False, p=...)`.

One documented approximation: the inspection field's suppression divides by max f_m, taken
over the guides' own cells (where the blurred flow peaks) instead of over all of F. Its effect
on the PMF is bounded by a test (total variation against the dense reference in `priors.py`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from mira.grid.occupancy import OccupancyGrid
from mira.planners.mira_prm import fields as F
from mira.planners.mira_prm import flow as FL
from mira.planners.mira_prm.guides import Guide, stacked_polylines
from mira.planners.mira_prm.priors import PRIOR_NAMES, PriorConfig, build_priors
from mira.planners.prepared import grid_pool

_EMPTY_CELLS = np.zeros((0, 2), dtype=np.int64)
_NO_REGION = np.zeros((1, 1), dtype=np.bool_)


def gaussian_weights(sigma: float, truncate: float = 4.0) -> np.ndarray:
    """scipy.ndimage.gaussian_filter's 1D kernel: radius int(truncate sigma + 0.5), sum 1."""
    rad = int(truncate * float(sigma) + 0.5)
    x = np.arange(-rad, rad + 1, dtype=np.float64)
    phi = np.exp(-0.5 / (sigma * sigma) * x**2)
    return phi / phi.sum()


@dataclass(eq=False)
class MissionPriors:
    """What the sampler and adaptive k need of one mission's priors (spec sections 3-4, 6)."""

    grid: OccupancyGrid
    d2: np.ndarray
    cfg: PriorConfig
    guides: Sequence[Guide]
    poses: np.ndarray
    gp: np.ndarray
    comp_cum: np.ndarray
    flow_cells: np.ndarray
    flow_cum: np.ndarray
    row_blur: np.ndarray
    wts: np.ndarray
    wcum: np.ndarray
    flow_max: float
    insp_cells: np.ndarray
    insp_cum: np.ndarray
    insp_starts: np.ndarray
    pose_cum: np.ndarray
    active_weights: dict[str, float] = field(default_factory=dict)
    _gmax: float | None = None

    @property
    def gmax(self) -> float:
        """max over F of the unnormalised geometry field (the map's prepared value, or
        computed on first use when none was given)."""
        if self._gmax is None:
            self._gmax = float(F.g_raw_max(self.grid.free, self.d2, self.gp))
        return self._gmax

    def release(self) -> None:
        """Give the pooled row-blur array back (the priors cannot draw afterwards)."""
        if self.row_blur.ndim == 2 and self.row_blur.shape != (1, 1):
            FL.release_row_blur(self.row_blur, self.flow_cells, self.wts)
            self.row_blur = np.zeros((1, 1))
            self.flow_cells = _EMPTY_CELLS
            self.flow_cum = np.zeros(0)

    def k_for(self, cells: np.ndarray, bands: tuple[int, int, int], adaptive: bool) -> np.ndarray:
        """Adaptive k at each cell: bands (hi, mid, base) by the normalised geometry field."""
        cells = np.ascontiguousarray(np.asarray(cells, dtype=np.int64).reshape(-1, 2))
        hi, mid, base = bands
        gmax = self.gmax if adaptive else 0.0
        return F.k_at(self.grid.free, self.d2, cells, self.gp, gmax, hi, mid, base, adaptive)

    def draw(self, count: int, rng: np.random.Generator, taken: np.ndarray,
             region: np.ndarray | None = None, replace: bool = False) -> np.ndarray:
        """`count` cells from p (restricted to `region`), never a cell marked in `taken`.

        Without replacement every drawn cell is marked in `taken`. The run's generator supplies
        the uniforms in blocks, so a run key always draws the same cells. When the proposal
        budget runs out (a region or free set nearly exhausted), the rest is drawn from the
        dense reference PMF, which continues the same successive sampling exactly.
        """
        out = np.empty((max(int(count), 0), 2), dtype=np.int64)
        if count <= 0:
            return out
        use_region = region is not None
        reg = np.ascontiguousarray(region, dtype=np.bool_) if use_region else _NO_REGION
        budget = 1000 + 64 * int(count)
        done = 0
        while done < count and budget > 0:
            u = rng.random(max(256, 24 * (count - done)))
            done, _, props = FL.draw(
                self.grid.free, self.d2, self.comp_cum, self.gp, self.flow_cells,
                self.flow_cum, self.row_blur, self.wts, self.wcum, self.flow_max,
                self.cfg.gamma_s, self.insp_cells, self.insp_cum, self.insp_starts,
                self.pose_cum, reg, use_region, taken, replace, u, out, done, budget)
            budget -= props
        if done < count:
            rest = self._dense_draw(count - done, rng, taken, reg if use_region else None)
            out[done:done + len(rest)] = rest
            done += len(rest)
        return out[:done]

    def _dense_draw(self, count: int, rng: np.random.Generator, taken: np.ndarray,
                    region: np.ndarray | None) -> np.ndarray:
        """Successive sampling from the dense PMF over the cells not yet taken."""
        w = np.where(taken, 0.0, self.dense_p())
        if region is not None:
            w = np.where(region, w, 0.0)
        flat = np.flatnonzero(w.ravel() > 0)
        if len(flat) == 0:
            return _EMPTY_CELLS
        weights = w.ravel()[flat]
        pick = rng.choice(flat, size=min(count, len(flat)), replace=False,
                          p=weights / weights.sum())
        cells = np.column_stack(np.unravel_index(pick, self.grid.shape)).astype(np.int64)
        taken[cells[:, 0], cells[:, 1]] = True
        return cells

    def dense_p(self) -> np.ndarray:
        """The mixture PMF on every cell, as this sampler draws it (for figures and fallbacks)."""
        return build_priors(self.grid, self.poses, self.guides, self.cfg,
                            flow_max=self.flow_max if self.flow_max > 0 else None).p


def geometry_params(cfg: PriorConfig) -> np.ndarray:
    """The geometry kernels' constants gp = (d0, sb, w_ref, w_min, lam)."""
    return np.array([cfg.d0, cfg.sb, cfg.w_ref, cfg.w_min, cfg.lam], dtype=np.float64)


def build_mission_priors(grid: OccupancyGrid, d2: np.ndarray, poses: np.ndarray,
                         guides: Sequence[Guide], cfg: PriorConfig | None = None,
                         gmax: float | None = None) -> MissionPriors:
    """Everything the sampler needs of a mission's priors, built along the guides and poses
    (`gmax`: the map's prepared max of the geometry field, else computed when first needed)."""
    cfg = cfg or PriorConfig()
    free = grid.free
    h, w = grid.shape
    on = cfg.active()
    gp = geometry_params(cfg)
    wts = gaussian_weights(cfg.sigma_m)
    rad = (len(wts) - 1) // 2
    wcum = np.cumsum(wts)
    wcum[-1] = 1.0 + 1e-12  # a uniform in [0, 1) always finds an offset
    if on["mission_flow"]:
        stacked, starts = stacked_polylines(guides)
        counts = grid_pool((h, w), "leg-count", np.int32, 0)
        count = counts.borrow()
        flow_cells = FL.leg_cells(stacked, starts, h, w, count)
        row_blur = FL.row_blur(count, flow_cells, wts)
        count[flow_cells[:, 0], flow_cells[:, 1]] = 0
        counts.give_back(count)
        flow_max = float(FL.flow_max_on(free, row_blur, flow_cells, wts))
        flow_cum = FL.flow_weights(flow_cells, h, w, rad)
    else:
        flow_cells, row_blur, flow_max = _EMPTY_CELLS, np.zeros((1, 1)), 0.0
        flow_cum = np.zeros(0)
    if on["inspection"]:
        seen = dict.fromkeys(map(tuple, np.asarray(poses, dtype=np.int64).reshape(-1, 2).tolist()))
        uniq = np.array([q for q in seen if free[q]], dtype=np.int64).reshape(-1, 2)
        insp_cells, insp_cum, insp_starts = FL.pose_windows(free, d2, uniq)
        pose_mass = np.array([insp_cum[insp_starts[i + 1] - 1] if insp_starts[i + 1] >
                              insp_starts[i] else 0.0 for i in range(len(uniq))])
        pose_cum = np.cumsum(pose_mass)
    else:
        insp_cells, insp_cum = _EMPTY_CELLS, np.zeros(0)
        insp_starts, pose_cum = np.zeros(1, dtype=np.int64), np.zeros(0)
    has_mass = {
        "geometry": grid.free_count > 0,
        "mission_flow": len(flow_cells) > 0 and flow_max > 0,
        "inspection": len(pose_cum) > 0 and pose_cum[-1] > 0,
    }
    weights = cfg.weight_map()
    live = [n for n in PRIOR_NAMES if on[n] and has_mass[n] and weights[n] > 0
            and math.isfinite(weights[n])]
    total = sum(weights[n] for n in live)
    active = {n: weights[n] / total for n in live}
    if active:
        parts = [cfg.eps] + [(1.0 - cfg.eps) * active.get(n, 0.0) for n in PRIOR_NAMES]
        comp_cum = np.cumsum(parts)
        last = max(i for i, n in enumerate(PRIOR_NAMES, start=1) if n in active)
        comp_cum[last:] = 1.0  # rounding never reaches a component past the last active one
    else:
        comp_cum = np.ones(4)
    return MissionPriors(
        grid=grid, d2=d2, cfg=cfg, guides=list(guides), poses=np.asarray(poses), gp=gp,
        comp_cum=np.ascontiguousarray(comp_cum), flow_cells=flow_cells,
        flow_cum=np.ascontiguousarray(flow_cum), row_blur=row_blur, wts=wts, wcum=wcum,
        flow_max=flow_max, insp_cells=insp_cells,
        insp_cum=insp_cum, insp_starts=insp_starts, pose_cum=np.ascontiguousarray(pose_cum),
        active_weights=active, _gmax=gmax)
