"""Per-query diagnosis of a leg (spec 7.3) and the marginal-gain cooldown test (spec 7.5).

Everything here is a pure function over arrays: the roadmap and the query loop live elsewhere
and pass in node positions, guide samples and the query result.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from mira.planners.graph.kernels import polyline_distance, support_stats


@dataclass(frozen=True)
class DiagnoseConfig:
    """Constants of the diagnosis (spec 7.3 / 7.5 / section 10 defaults)."""

    RANGES: ClassVar[dict] = {"score_weights": (0.0, 1.0), "eta_L": (0.0, 1.0),
        "eta_S": (0.0, 1.0), "support_norm": (1e-6, 1e12), "dt_cap": (1e-6, 1e12),
        "dev_cap": (1e-6, 1e12), "sl_cap": (1e-6, 1e12)}
    """Declared ranges (mira.planners.parameters; unlisted fields: their type's range)."""

    rho_s: float = 1.0  # a sample is unsupported when delta_u > rho_s
    zeta: float = 1.0  # severe iff support_excess >= zeta
    support_cap: float = 3.0  # S = mean(min(delta_u, support_cap))
    dt_cap: float = 0.30  # detour normaliser in the score; value of Dt on failure
    dev_cap: float = 2.0  # deviation normaliser in the score; value of Dev on failure
    sl_cap: float = 0.5  # search-load normaliser in the score
    score_weights: tuple = (0.20, 0.25, 0.25, 0.20, 0.10)  # S, Uf, Dt, Dev, SL
    eta_L: float = 0.01  # length-gain threshold of the cooldown
    eta_S: float = 0.02  # score-gain threshold of the cooldown
    support_norm: float = 2.0  # S normaliser in the score: min(S / support_norm, 1)


@dataclass(frozen=True, eq=False)
class Diagnosis:
    """The five diagnosis components of one query, its score, and the per-sample evidence."""

    support: float
    unsupported_fraction: float
    support_excess: float
    severe: bool
    detour: float
    deviation: float
    search_load: float
    score: float
    delta: np.ndarray  # (K,) dn(u)/h per guide sample
    path_dist: np.ndarray  # (K,) distance of each sample to the raw path polyline; inf on failure
    success: bool
    raw_length: float
    rho_s: float = 1.0
    """The support radius (in h) the evidence was measured with: refinement's too."""


def point_polyline_distance(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Exact Euclidean distance from each point to a polyline (inf for an empty polyline).

    A one-vertex polyline is a single point.
    """
    pts = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 2))
    poly = np.ascontiguousarray(np.asarray(polyline, dtype=np.float64).reshape(-1, 2))
    return polyline_distance(pts, poly)


def _detour(success: bool, raw_length: float, guide_length: float,
            cfg: DiagnoseConfig) -> float:
    """Dt = max(0, L_raw / L_guide - 1) on success (0 for a zero guide length); dt_cap if failed."""
    if not success:
        return cfg.dt_cap
    if guide_length <= 0.0:
        return 0.0
    return max(0.0, float(raw_length) / float(guide_length) - 1.0)


def diagnosis_score(support: float, uf: float, detour: float, deviation: float,
                    search_load: float, cfg: DiagnoseConfig = DiagnoseConfig()) -> float:
    """The weighted score in [0, 1] of spec 7.3 (every term clipped to [0, 1])."""
    terms = (
        min(support / cfg.support_norm, 1.0),
        min(uf, 1.0),
        min(detour / cfg.dt_cap, 1.0),
        min(deviation / cfg.dev_cap, 1.0),
        min(search_load / cfg.sl_cap, 1.0),
    )
    return float(sum(w * t for w, t in zip(cfg.score_weights, terms, strict=True)))


def diagnose(samples: np.ndarray, nodes: np.ndarray, h: float, *, success: bool,
             raw_path: np.ndarray | None, raw_length: float, guide_length: float,
             expansions: int, n_nodes: int, cfg: DiagnoseConfig = DiagnoseConfig()
             ) -> Diagnosis:
    """Diagnose one roadmap query against its guide samples (spec 7.3).

    With K = 0 samples, S, Uf, Es and (on success) Dev are defined as 0 and `delta` /
    `path_dist` are empty. On failure Dt = dt_cap and Dev = dev_cap (score terms 1) and
    `path_dist` is inf for every sample.
    """
    if success and raw_path is None:
        raise ValueError("a successful query needs its raw_path")
    samples = np.ascontiguousarray(np.asarray(samples, dtype=np.float64).reshape(-1, 2))
    nodes = np.ascontiguousarray(np.asarray(nodes, dtype=np.float64).reshape(-1, 2))
    delta, support, uf, q90 = support_stats(samples, nodes, float(h), cfg.rho_s,
                                            cfg.support_cap, 0.9)
    es = max(0.0, q90 - 1.0)
    if success:
        path_dist = point_polyline_distance(samples, raw_path)
        deviation = float(path_dist.mean() / h) if len(samples) else 0.0
    else:
        path_dist = np.full(len(samples), np.inf)
        deviation = cfg.dev_cap
    success = bool(success)
    detour = _detour(success, raw_length, guide_length, cfg)
    search_load = float(expansions) / float(max(int(n_nodes), 1))
    score = diagnosis_score(support, uf, detour, deviation, search_load, cfg)
    return Diagnosis(
        support=support, unsupported_fraction=uf, support_excess=es,
        severe=bool(es >= cfg.zeta),
        detour=detour, deviation=deviation, search_load=search_load, score=score,
        delta=delta, path_dist=path_dist, success=success,
        raw_length=float(raw_length), rho_s=float(cfg.rho_s),
    )


def gains_below(prev: Diagnosis, cur: Diagnosis, cfg: DiagnoseConfig = DiagnoseConfig()) -> bool:
    """Spec 7.5: True iff both queries succeeded and gL < eta_L and gS < eta_S."""
    if not (prev.success and cur.success):
        return False
    g_len = (prev.raw_length - cur.raw_length) / prev.raw_length if prev.raw_length > 0 else 0.0
    g_score = prev.score - cur.score
    return bool(g_len < cfg.eta_L and g_score < cfg.eta_S)
