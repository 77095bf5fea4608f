"""MIRA-PRM's per-mission state and its build step (priors, initial roadmap, guides).

The session is what one mission run keeps between legs; both the query loop
(`mira_prm.planner`) and map-update handling (`mira_prm.repair`, whose full-rebuild control
builds a fresh session) use it, so it lives here, below both of them.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from mira.grid.occupancy import OccupancyGrid
from mira.planners.base import TimeBreakdown
from mira.planners.graph.roadmap import Roadmap
from mira.planners.mira_prm.config import MiraConfig
from mira.planners.mira_prm.fields import edt_sq
from mira.planners.mira_prm.guides import Guide, guide_samples, mission_guides
from mira.planners.mira_prm.sampler import MissionPriors, build_mission_priors
from mira.planners.prm import prm_star_k, unique_poses


@dataclass
class PairState:
    """Per unordered pose pair: visits, refinement batches so far, cooldown visits left."""

    visits: int = 0
    batches: int = 0
    cool_left: int = 0


@dataclass
class Session:
    """Everything one mission run keeps between legs."""

    grid: OccupancyGrid
    poses: np.ndarray
    cfg: MiraConfig
    rng: np.random.Generator
    ceiling: int | None
    guides: list[Guide]
    priors: MissionPriors
    roadmap: Roadmap
    h: float
    n0: int
    b_max: int
    samples: list[np.ndarray]
    d2: np.ndarray
    """Squared clearance of the current grid (fields.edt_sq), shared by guides and snapping."""
    added: int = 0
    pairs: dict[tuple, PairState] = field(default_factory=dict)
    refined: list[int] = field(default_factory=list)

    def remaining_budget(self) -> int:
        """Feedback nodes still allowed: global budget and, under a ceiling, resident room."""
        rem = self.b_max - self.added
        if self.ceiling is not None:
            rem = min(rem, self.ceiling - self.roadmap.resident)
        return max(0, rem)

    def k_for(self, cells: np.ndarray) -> np.ndarray:
        """Adaptive k at each cell (k0 everywhere when adaptive connectivity is off)."""
        return connection_k(self.cfg, self.priors, cells, self.roadmap.resident + len(cells))


def connection_k(cfg: MiraConfig, priors: MissionPriors, cells: np.ndarray,
                 n: int) -> np.ndarray:
    """k at each cell: the adaptive bands, raised to PRM*'s k(n) when `connect_star` is on."""
    k = priors.k_for(cells, cfg.k_bands(), cfg.adaptive_k)
    return np.maximum(k, prm_star_k(n)) if cfg.connect_star else k


def build_session(cfg: MiraConfig, grid: OccupancyGrid, poses: np.ndarray,
                  rng: np.random.Generator, ceiling: int | None, n0: int, b_max: int,
                  times: TimeBreakdown) -> Session:
    """A fresh session on `grid`: guides and priors, n0 nodes (poses reserved), adaptive k."""
    t0 = time.perf_counter()
    d2 = edt_sq(grid.free)
    guides = mission_guides(grid, poses, cfg.coarse_factor, d2)
    priors = build_mission_priors(grid, d2, poses, guides, cfg.priors)
    t1 = time.perf_counter()
    reserved = unique_poses(poses)
    taken = np.zeros(grid.shape, dtype=bool)
    taken[reserved[:, 0], reserved[:, 1]] = True
    cells = np.vstack([reserved, priors.draw(n0 - len(reserved), rng, taken)])
    rm = Roadmap(grid, capacity=max(64, n0 + b_max + cfg.repair_nodes + 8),
                 neighbours=cfg.neighbours)
    rm.add_nodes(cells)
    h = math.sqrt(grid.free_count / max(n0, 1))
    samples = [guide_samples(g, cfg.guide_spacing * h) for g in guides]
    t2 = time.perf_counter()
    rm.connect_all(connection_k(cfg, priors, rm.cells, rm.resident))
    t3 = time.perf_counter()
    times.priors += t1 - t0
    times.sampling += t2 - t1
    times.connection += t3 - t2
    return Session(grid, poses, cfg, rng, ceiling, guides, priors, rm, h, n0, b_max,
                   samples, d2)


def pair_key(a: np.ndarray, b: np.ndarray) -> tuple:
    """The unordered pose-pair key of a leg a -> b (its `Session.pairs` entry)."""
    return tuple(sorted((tuple(a.tolist()), tuple(b.tolist()))))
