"""Map updates between legs: MIRA-PRM's local repair, and the full-rebuild control (Exp.5).

Only closures (free -> obstacle) are supported. Under a closure a pair that was blocked stays
blocked, so the tested-pair memory stays valid; only the live edges near the change are
re-checked.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial import cKDTree

from mira.planners.base import TimeBreakdown
from mira.planners.geometry.collision import pairs_free
from mira.planners.mira_prm.fields import edt_sq_close, mark_near
from mira.planners.mira_prm.guides import (
    CoarseMap,
    Guide,
    coarse_free,
    guide_cells,
    guide_samples,
    leg_guide,
)
from mira.planners.mira_prm.sampler import build_mission_priors
from mira.planners.mira_prm.session import Session, build_session, pair_key

if TYPE_CHECKING:
    from mira.planners.base import MapUpdate

REPAIR_MODES = ("local", "rebuild")
"""How a closure is handled: MIRA-PRM's local repair, or the full-rebuild control."""


def _delta_mask(shape: tuple[int, int], cells: np.ndarray) -> np.ndarray:
    mask = np.zeros(shape, dtype=bool)
    mask[cells[:, 0], cells[:, 1]] = True
    return mask


def _guide_touched(guide: Guide, touched: np.ndarray, touched_blocks: np.ndarray,
                   factor: int) -> bool:
    """Could the closure change this guide? Its coarse blocks (or, for a fine-grid guide, its
    cells) hold a closed cell or a cell whose clearance changed. An infeasible leg stays so."""
    if not guide.feasible:
        return False
    if not guide.coarse:
        cells = guide_cells(guide)
        return bool(touched[cells[:, 0], cells[:, 1]].any())
    if guide.factor != factor:  # a pyramid guide: its blocks are of another size
        cells = guide_cells(guide)
        return bool(touched[cells[:, 0], cells[:, 1]].any())
    blocks = guide.polyline // factor
    return bool(touched_blocks[blocks[:, 0], blocks[:, 1]].any())


def apply_update(ses: Session, upd: MapUpdate, times: TimeBreakdown,
                 repair: str) -> tuple[Session, dict]:
    """Apply a closure with the repair mode (`REPAIR_MODES`); returns the session (a new one
    after a full rebuild) and the event fields."""
    if repair == "rebuild":
        return full_rebuild(ses, upd, times)
    return local_repair(ses, upd, times)


def full_rebuild(ses: Session, upd: MapUpdate,
                 times: TimeBreakdown) -> tuple[Session, dict]:
    """The control: priors and roadmap rebuilt from scratch on the new grid, all state reset."""
    t0 = time.perf_counter()
    grid = ses.grid.with_blocked(upd.cells)
    new = build_session(ses.cfg, grid, ses.poses, ses.rng, ses.ceiling, ses.n0, ses.b_max,
                        times, cached=False)
    event = {
        "repair_checks": new.roadmap.collision_checks,
        "name": upd.name, "method": "full-rebuild", "repair_only_time_s":
        time.perf_counter() - t0, "repair_nodes": new.roadmap.n, "rebuild_nodes": new.roadmap.n,
        "nodes_deleted": ses.roadmap.resident, "edges_deleted": ses.roadmap.n_edges,
        "resident_max_before": ses.roadmap.resident_max,
        "_old_checks": ses.roadmap.collision_checks, "_old_added": ses.added,
    }
    ses.release()
    return new, event


def local_repair(ses: Session, upd: MapUpdate, times: TimeBreakdown) -> tuple[Session, dict]:
    """Drop what the closure invalidates, resample near it, reconnect; keep everything else."""
    t0 = time.perf_counter()
    cfg, rm = ses.cfg, ses.roadmap
    checks0 = rm.collision_checks
    cells = np.unique(np.asarray(upd.cells, dtype=np.int64).reshape(-1, 2), axis=0)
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

    t_prior = time.perf_counter()
    ses.d2 = ses.d2.copy()  # the map's prepared clearance is shared: never change it in place
    d2_changed = edt_sq_close(ses.d2, cells)
    touched = delta.copy()
    touched[d2_changed[:, 0], d2_changed[:, 1]] = True
    cmap = CoarseMap(cfg.coarse_factor, coarse_free(grid.free, cfg.coarse_factor), ses.d2)
    touched_blocks = np.zeros(cmap.free.shape, dtype=bool)
    for hit_cells in (cells, d2_changed):
        touched_blocks[hit_cells[:, 0] // cfg.coarse_factor,
                       hit_cells[:, 1] // cfg.coarse_factor] = True
    first_leg = upd.before_leg
    changed = []
    crossed_cells = []
    for j in range(first_leg, len(ses.poses) - 1):
        old = ses.guides[j]
        if not _guide_touched(old, touched, touched_blocks, cfg.coarse_factor):
            continue
        old_cells = guide_cells(old)
        hit = bool(delta[old_cells[:, 0], old_cells[:, 1]].any())
        new = leg_guide(grid, ses.poses[j], ses.poses[j + 1], cfg.coarse_factor, cmap=cmap)
        if hit or not np.array_equal(new.polyline, old.polyline):
            changed.append(j)
            ses.guides[j] = new
            ses.samples[j] = guide_samples(new, cfg.guide_spacing * ses.h)
            if hit and new.feasible:
                crossed_cells.append(guide_cells(new))
    old_priors = ses.priors
    ses.priors = build_mission_priors(grid, ses.d2, ses.poses, ses.guides, cfg.priors)
    old_priors.release()
    times.priors += time.perf_counter() - t_prior
    if len(affected):
        rm.connect_nodes(affected, ses.k_for(rm.cells[affected]))

    region = np.zeros(grid.shape, dtype=bool)
    mark_near(region, cells, r_rep)
    for gc in crossed_cells:
        mark_near(region, gc, ses.h)
    region &= grid.free
    n_rep = min(cfg.repair_nodes, ses.remaining_budget())
    taken = np.zeros(grid.shape, dtype=bool)
    live = rm.cells[rm.alive]
    taken[live[:, 0], live[:, 1]] = True
    new_cells = ses.priors.draw(n_rep, ses.rng, taken, region=region)
    before = rm.n
    if len(new_cells):
        rm.insert_and_connect(new_cells, ses.k_for(new_cells))
    repair_nodes = rm.n - before
    ses.added += repair_nodes
    ses.refined.extend(range(before, rm.n))

    for j in changed:
        st = ses.pairs.get(pair_key(ses.poses[j], ses.poses[j + 1]))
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
