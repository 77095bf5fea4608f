"""Map updates between legs: MIRA-PRM's local repair, and the full-rebuild control (Exp.5).

Only closures (free -> obstacle) are supported. Under a closure a pair that was blocked stays
blocked, so the tested-pair memory stays valid; only the live edges near the change are
re-checked.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from mira.geometry import pairs_free
from mira.planners.base import TimeBreakdown
from mira.planners.mira_prm.guides import coarse_map, guide_cells, guide_samples, leg_guide
from mira.planners.mira_prm.priors import build_priors
from mira.planners.mira_prm.sampling import k_field, sample_weighted

if TYPE_CHECKING:
    from mira.planners.base import MapUpdate
    from mira.planners.mira_prm.planner import MiraPRMPlanner, Session


def _delta_mask(shape: tuple[int, int], cells: np.ndarray) -> np.ndarray:
    mask = np.zeros(shape, dtype=bool)
    mask[cells[:, 0], cells[:, 1]] = True
    return mask


def _near(mask: np.ndarray, cells: np.ndarray, radius: float) -> np.ndarray:
    """Cells within `radius` of `mask` (an EDT on the window around the cells only)."""
    pad = int(np.ceil(radius)) + 1
    lo = np.maximum(cells.min(axis=0) - pad, 0)
    hi = np.minimum(cells.max(axis=0) + pad + 1, mask.shape)
    out = np.zeros(mask.shape, dtype=bool)
    window = mask[lo[0]:hi[0], lo[1]:hi[1]]
    out[lo[0]:hi[0], lo[1]:hi[1]] = ndimage.distance_transform_edt(~window) <= radius
    return out


def apply_update(planner: MiraPRMPlanner, ses: Session, upd: MapUpdate,
                 times: TimeBreakdown) -> tuple[Session, dict]:
    """Apply a closure with the planner's repair mode; returns the session and event fields."""
    if planner.repair == "rebuild":
        return full_rebuild(planner, ses, upd, times)
    return local_repair(ses, upd, times)


def full_rebuild(planner: MiraPRMPlanner, ses: Session, upd: MapUpdate,
                 times: TimeBreakdown) -> tuple[Session, dict]:
    """The control: priors and roadmap rebuilt from scratch on the new grid, all state reset."""
    t0 = time.perf_counter()
    grid = ses.grid.with_blocked(upd.cells)
    new = planner._build(grid, ses.poses, ses.rng, ses.ceiling, ses.n0, ses.b_max, times)
    event = {
        "repair_checks": new.roadmap.collision_checks,
        "name": upd.name, "method": "full-rebuild", "repair_only_time_s":
        time.perf_counter() - t0, "repair_nodes": new.roadmap.n, "rebuild_nodes": new.roadmap.n,
        "nodes_deleted": ses.roadmap.resident, "edges_deleted": ses.roadmap.n_edges,
        "resident_max_before": ses.roadmap.resident_max,
        "_old_checks": ses.roadmap.collision_checks, "_old_added": ses.added,
    }
    return new, event


def local_repair(ses: Session, upd: MapUpdate, times: TimeBreakdown) -> tuple[Session, dict]:
    """Drop what the closure invalidates, resample near it, reconnect; keep everything else."""
    t0 = time.perf_counter()
    cfg, rm = ses.cfg, ses.roadmap
    checks0 = rm.collision_checks
    cells = np.asarray(upd.cells, dtype=np.int64).reshape(-1, 2)
    grid = ses.grid.with_blocked(cells)
    delta = _delta_mask(grid.shape, cells)
    rm.grid = grid
    ses.grid = grid

    in_delta = np.flatnonzero(rm.alive & delta[rm.cells[:, 0], rm.cells[:, 1]])
    nodes_deleted = rm.retire_nodes(in_delta)

    edges = rm.edge_array()
    lo, hi = cells.min(axis=0) - 1, cells.max(axis=0) + 1
    if len(edges):
        a, b = rm.cells[edges[:, 0]], rm.cells[edges[:, 1]]
        emin, emax = np.minimum(a, b), np.maximum(a, b)
        near = np.all(emax >= lo, axis=1) & np.all(emin <= hi, axis=1)
        bad = np.zeros(len(edges), dtype=bool)
        cand = np.flatnonzero(near)
        if len(cand):
            ok = pairs_free(grid.free, rm.cells, np.ascontiguousarray(edges[cand]))
            rm.collision_checks += len(cand)
            bad[cand[~ok]] = True
        lost = np.unique(edges[bad].ravel())
        edges_deleted = rm.retire_edges_where(bad)
    else:
        lost = np.empty(0, dtype=np.int64)
        edges_deleted = 0

    r_rep = cfg.repair_radius * ses.h
    alive_idx = np.flatnonzero(rm.alive)
    dist, _ = cKDTree(cells.astype(np.float64)).query(rm.cells[alive_idx].astype(np.float64))
    affected = np.union1d(alive_idx[dist <= r_rep], lost[rm.alive[lost]])
    if len(affected):
        rm.try_pairs(rm.knn_pairs(affected, ses.k_for(rm.cells[affected])))

    t_prior = time.perf_counter()
    first_leg = upd.before_leg
    changed = []
    crossed = np.zeros(grid.shape, dtype=bool)
    cmap = coarse_map(grid, cfg.coarse_factor)
    for j in range(first_leg, len(ses.poses) - 1):
        old = ses.guides[j]
        if old.feasible:
            gc = guide_cells(old)
            inside = (gc[:, 0] >= 0) & (gc[:, 0] < grid.height) & (gc[:, 1] >= 0) & (
                gc[:, 1] < grid.width)
            gc = gc[inside]
            hit = delta[gc[:, 0], gc[:, 1]].any()
        else:
            hit = False
        new = leg_guide(grid, ses.poses[j], ses.poses[j + 1], cfg.coarse_factor, cmap=cmap)
        if hit or not np.array_equal(new.polyline, old.polyline):
            changed.append(j)
            ses.guides[j] = new
            ses.samples[j] = guide_samples(new, cfg.guide_spacing * ses.h)
            if hit and new.feasible:
                ng = guide_cells(new)
                crossed[ng[:, 0], ng[:, 1]] = True
    ses.priors = build_priors(grid, ses.poses, ses.guides, cfg.priors)
    ses.k_of_cell = k_field(ses.priors.g, cfg)
    times.priors += time.perf_counter() - t_prior

    region = _near(delta, cells, r_rep)
    if crossed.any():
        region |= ndimage.distance_transform_edt(~crossed) <= ses.h
    region &= grid.free
    n_rep = min(cfg.repair_nodes, ses.remaining_budget())
    reserved = rm.cells[rm.alive]
    new_cells = sample_weighted(grid, ses.priors.p, reserved, n_rep, ses.rng, region=region)
    before = rm.n
    if len(new_cells):
        rm.insert_and_connect(new_cells, ses.k_for(new_cells))
    repair_nodes = rm.n - before
    ses.added += repair_nodes
    ses.refined.extend(range(before, rm.n))

    for j in changed:
        key = tuple(sorted((tuple(ses.poses[j].tolist()), tuple(ses.poses[j + 1].tolist()))))
        st = ses.pairs.get(key)
        if st is not None:
            st.batches = 0
            st.cool_left = 0
    event = {
        "repair_checks": rm.collision_checks - checks0,
        "name": upd.name, "method": "local-repair",
        "repair_only_time_s": time.perf_counter() - t0, "repair_nodes": repair_nodes,
        "nodes_deleted": nodes_deleted, "edges_deleted": edges_deleted,
        "affected_nodes": int(len(affected)), "guides_changed": len(changed),
    }
    return ses, event
