"""Inference over unit-level values: bootstrap CIs, sign-flip tests, multiplicity and tests.

Pure functions over numpy arrays (experiments.md sections 4-5): the topology-stratified
map-cluster bootstrap (Exp.9), the map-level sign-flip permutation test, Holm's adjustment,
the development campaigns' mission-level paired tests (Wilcoxon, paired t, paired bootstrap)
and Friedman's test with Kendall's W (Exp.1-8), and the clearance non-inferiority check (Exp.9).
The scores, seed aggregation and pairing that produce the values are in ``mira.analysis.stats``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats
from statsmodels.stats.multitest import multipletests

from mira.analysis.stats import FloatArray
from mira.util.protocol import RESAMPLES

N_PAIRED_BOOTSTRAP = 10_000
"""Paired mission bootstrap replicates (Exp.1-8)."""

EXACT_MAX_MAPS = 20
"""The sign-flip test enumerates all 2^M sign vectors up to this many maps."""

SIGN_FLIP_TOL = 1e-12
"""Absolute tolerance in the sign-flip count |T*| >= |T_obs| - tol."""

CLEARANCE_MARGIN = -0.5
"""Non-inferiority margin for q10(MIRA) - q10(b) of the minimum clearance, in cells [DC]."""

RngLike = np.random.Generator | int | None


# ---------------------------------------------------------------------------------------------
# Topology-stratified map-cluster bootstrap
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class BootstrapCI:
    """A point estimate with its percentile bootstrap interval."""

    estimate: float
    low: float
    high: float
    n_resamples: int
    level: float = 0.95


@dataclass(frozen=True)
class MapClusters:
    """Units encoded by map, and maps by topology family."""

    maps: np.ndarray
    """Map labels, one per map (sorted)."""
    families: np.ndarray
    """The family of each map."""
    unit_map: np.ndarray
    """The map index of each unit."""

    @property
    def n_maps(self) -> int:
        """Number of maps (including maps with no unit, from a roster)."""
        return len(self.maps)


def map_clusters(maps: Any, families: Any,
                 roster: Mapping[Any, Any] | None = None) -> MapClusters:
    """Encode per-unit map and family labels; ``roster`` (map -> family) adds unit-less maps."""
    unit_maps = np.asarray(maps, dtype=object)
    unit_fams = np.asarray(families, dtype=object)
    if unit_maps.shape != unit_fams.shape or unit_maps.ndim != 1:
        raise ValueError("maps and families must be 1-D and of the same length")
    fam_of: dict[Any, Any] = dict(roster or {})
    for m, f in zip(unit_maps, unit_fams, strict=True):
        if fam_of.setdefault(m, f) != f:
            raise ValueError(f"map {m!r} belongs to two families: {fam_of[m]!r} and {f!r}")
    labels = sorted(fam_of, key=str)
    code = {m: i for i, m in enumerate(labels)}
    return MapClusters(
        maps=np.array(labels, dtype=object),
        families=np.array([fam_of[m] for m in labels], dtype=object),
        unit_map=np.array([code[m] for m in unit_maps], dtype=np.int64),
    )


def draw_map_counts(clusters: MapClusters, n_resamples: int,
                    rng: np.random.Generator) -> np.ndarray:
    """A (B, M) count matrix: within each family, as many of its maps drawn with replacement.

    Per family of n maps: a (B, n) matrix of uniform map draws, counted per row by one
    ``bincount`` (a multinomial(n, 1/n) row each, without a Python loop over resamples).
    """
    counts = np.zeros((n_resamples, clusters.n_maps), dtype=np.int64)
    for fam in sorted(set(clusters.families), key=str):
        cols = np.flatnonzero(clusters.families == fam)
        size = len(cols)
        draws = rng.integers(0, size, size=(n_resamples, size))
        flat = (np.arange(n_resamples)[:, None] * size + draws).ravel()
        counts[:, cols] = np.bincount(flat, minlength=n_resamples * size).reshape(-1, size)
    return counts


@dataclass(frozen=True)
class Estimator:
    """A unit-level estimator in two forms: over map-count rows (vectorised) and plain."""

    name: str
    n_columns: int
    fast: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]
    """(values (n, k), unit_map (n,), counts (B, M)) -> (B,) estimates."""
    plain: Callable[[np.ndarray], float]
    """Resampled unit values (n*, k) -> the estimate."""


def _resampled_means(values: np.ndarray, unit_map: np.ndarray,
                     counts: np.ndarray) -> np.ndarray:
    """(B, k) column means of each resample, from per-map sums and unit counts."""
    n_maps = counts.shape[1]
    sums = np.zeros((n_maps, values.shape[1]))
    np.add.at(sums, unit_map, values)
    sizes = np.bincount(unit_map, minlength=n_maps).astype(float)
    with np.errstate(invalid="ignore", divide="ignore"):
        return (counts @ sums) / (counts @ sizes)[:, None]


def _fast_mean(values: np.ndarray, unit_map: np.ndarray, counts: np.ndarray) -> np.ndarray:
    return _resampled_means(values, unit_map, counts)[:, 0]


def _fast_diff(values: np.ndarray, unit_map: np.ndarray, counts: np.ndarray) -> np.ndarray:
    means = _resampled_means(values, unit_map, counts)
    return means[:, 0] - means[:, 1]


def _fast_ratio(values: np.ndarray, unit_map: np.ndarray, counts: np.ndarray) -> np.ndarray:
    means = _resampled_means(values, unit_map, counts)
    mb, mm = means[:, 0], means[:, 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        return 100 * (mb - mm) / mb


def _mean(x: np.ndarray) -> float:
    return float(np.mean(x)) if len(x) else float("nan")


def _plain_ratio(v: np.ndarray) -> float:
    mb, mm = np.float64(_mean(v[:, 0])), np.float64(_mean(v[:, 1]))
    with np.errstate(invalid="ignore", divide="ignore"):
        return float(100 * (mb - mm) / mb)


def _lerp(a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
    """numpy's quantile interpolation (same floating-point operations)."""
    diff = b - a
    return np.where(t >= 0.5, b - diff * (1 - t), a + diff * t)


def _resampled_quantile(v: np.ndarray, unit_map: np.ndarray, counts: np.ndarray,
                        q: float) -> np.ndarray:
    """(B,) linear-interpolated q-quantile of each resample via cumulative unit weights."""
    if len(v) == 0:
        return np.full(counts.shape[0], np.nan)
    order = np.argsort(v, kind="stable")
    ordered = v[order]
    cum = np.cumsum(counts[:, unit_map[order]], axis=1)
    total = cum[:, -1]
    h = (total - 1) * q
    lo = np.floor(h)
    hi = np.minimum(lo + 1, total - 1)
    last = len(v) - 1
    a = ordered[np.minimum((cum <= lo[:, None]).sum(axis=1), last)]
    b = ordered[np.minimum((cum <= hi[:, None]).sum(axis=1), last)]
    out = _lerp(a, b, h - lo)
    out[total == 0] = np.nan
    return out


def quantile_diff(q: float) -> Estimator:
    """Estimator ``quantile_q(column 0) - quantile_q(column 1)`` across units."""

    def fast(values: np.ndarray, unit_map: np.ndarray, counts: np.ndarray) -> np.ndarray:
        return (_resampled_quantile(values[:, 0], unit_map, counts, q)
                - _resampled_quantile(values[:, 1], unit_map, counts, q))

    def plain(v: np.ndarray) -> float:
        if len(v) == 0:
            return float("nan")
        return float(np.quantile(v[:, 0], q) - np.quantile(v[:, 1], q))

    return Estimator(f"q{100 * q:g}_diff", 2, fast, plain)


ESTIMATORS: dict[str, Estimator] = {
    "mean": Estimator("mean", 1, _fast_mean, lambda v: _mean(v[:, 0])),
    "diff": Estimator("diff", 2, _fast_diff, lambda v: _mean(v[:, 0]) - _mean(v[:, 1])),
    "ratio_effect": Estimator("ratio_effect", 2, _fast_ratio, _plain_ratio),
    "q10_diff": quantile_diff(0.10),
}
"""Built-in estimators. Columns: mean (x); diff (a, b): mean a - mean b; ratio_effect
(baseline, mira): 100 (mean b - mean mira) / mean b; q10_diff (a, b): q10(a) - q10(b)."""


def _estimator(estimator: str | Estimator) -> Estimator:
    return ESTIMATORS[estimator] if isinstance(estimator, str) else estimator


def _values_2d(values: Any, est: Estimator) -> np.ndarray:
    v = np.asarray(values, dtype=float)
    v = v[:, None] if v.ndim == 1 else v
    if v.ndim != 2 or v.shape[1] != est.n_columns:
        raise ValueError(f"estimator {est.name!r} needs {est.n_columns} value column(s)")
    return v


def cluster_replicates(values: Any, clusters: MapClusters, counts: np.ndarray,
                       estimator: str | Estimator = "mean") -> np.ndarray:
    """Vectorised bootstrap replicates: the estimator for every row of the count matrix."""
    est = _estimator(estimator)
    return est.fast(_values_2d(values, est), clusters.unit_map, np.asarray(counts))


def cluster_replicates_slow(values: Any, clusters: MapClusters, counts: np.ndarray,
                            estimator: str | Estimator = "mean") -> np.ndarray:
    """Reference loop: build each resample's unit list explicitly and apply the estimator."""
    est = _estimator(estimator)
    v = _values_2d(values, est)
    members = [np.flatnonzero(clusters.unit_map == m) for m in range(clusters.n_maps)]
    out = np.empty(len(counts))
    for r, row in enumerate(np.asarray(counts)):
        parts = [members[m] for m in range(clusters.n_maps) for _ in range(int(row[m]))]
        idx = np.concatenate(parts) if parts else np.zeros(0, dtype=np.int64)
        out[r] = est.plain(v[idx])
    return out


def percentile_ci(replicates: np.ndarray, estimate: float, level: float = 0.95) -> BootstrapCI:
    """Percentile interval of bootstrap replicates (NaN replicates ignored)."""
    tail = 100 * (1 - level) / 2
    reps = np.asarray(replicates, dtype=float)
    if not np.isfinite(reps).any():
        return BootstrapCI(float(estimate), np.nan, np.nan, len(reps), level)
    low, high = np.nanpercentile(reps, [tail, 100 - tail])
    return BootstrapCI(float(estimate), float(low), float(high), len(reps), level)


def _cluster_bootstrap(values: Any, maps: Any, families: Any, estimator: str | Estimator,
                       n_resamples: int, rng: RngLike, roster: Mapping[Any, Any] | None,
                       level: float, slow: bool) -> BootstrapCI:
    est = _estimator(estimator)
    v = _values_2d(values, est)
    clusters = map_clusters(maps, families, roster)
    counts = draw_map_counts(clusters, n_resamples, np.random.default_rng(rng))
    replicate = cluster_replicates_slow if slow else cluster_replicates
    return percentile_ci(replicate(v, clusters, counts, est), est.plain(v), level)


def cluster_bootstrap(values: Any, maps: Any, families: Any,
                      estimator: str | Estimator = "mean",
                      n_resamples: int = RESAMPLES, rng: RngLike = 0,
                      roster: Mapping[Any, Any] | None = None,
                      level: float = 0.95) -> BootstrapCI:
    """Topology-stratified map-cluster bootstrap percentile CI (vectorised)."""
    return _cluster_bootstrap(values, maps, families, estimator, n_resamples, rng, roster,
                              level, slow=False)


def cluster_bootstrap_slow(values: Any, maps: Any, families: Any,
                           estimator: str | Estimator = "mean",
                           n_resamples: int = RESAMPLES, rng: RngLike = 0,
                           roster: Mapping[Any, Any] | None = None,
                           level: float = 0.95) -> BootstrapCI:
    """The same bootstrap with a Python loop per resample (tests and benchmark only)."""
    return _cluster_bootstrap(values, maps, families, estimator, n_resamples, rng, roster,
                              level, slow=True)


# ---------------------------------------------------------------------------------------------
# Map-level sign-flip permutation test
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SignFlipResult:
    """Two-sided sign-flip test of the mean map-level effect."""

    statistic: float
    p_value: float
    n_maps: int
    n_sign_vectors: int
    exact: bool


def map_effects(diff: Any, maps: Any) -> pd.Series:
    """Map-level effect: the mean of the finite unit-level differences of each map."""
    d = pd.Series(np.asarray(diff, dtype=float))
    d = d.where(np.isfinite(d))
    return d.groupby(np.asarray(maps, dtype=object)).mean().dropna()


def _half_sums(effects: np.ndarray) -> np.ndarray:
    """sign . effects for every sign vector of ``effects`` (bit j set = map j flipped)."""
    bits = (np.arange(2 ** len(effects))[:, None] >> np.arange(len(effects))) & 1
    return (1 - 2 * bits) @ effects


def _count_exact(effects: np.ndarray) -> tuple[float, int]:
    """T_obs and the number of sign vectors with |T*| >= |T_obs| - tol (meet in the middle)."""
    m = len(effects)
    low, high = _half_sums(effects[: m // 2]), _half_sums(effects[m // 2:])
    t_all = (low[:, None] + high[None, :]) / m
    t_obs = t_all[0, 0]
    return float(t_obs), int((np.abs(t_all) >= abs(t_obs) - SIGN_FLIP_TOL).sum())


def sign_flip_test(effects: Any, n_monte_carlo: int = 100_000, rng: RngLike = 0,
                   exact_max: int = EXACT_MAX_MAPS) -> SignFlipResult:
    """Two-sided sign-flip test; exact over all 2^M vectors when M <= exact_max.

    Non-finite effects (maps with no defined effect) drop out. Monte-Carlo p-values are
    ``(count + 1) / (n + 1)``.
    """
    e = np.asarray(effects, dtype=float)
    e = e[np.isfinite(e)]
    m = len(e)
    if m == 0:
        return SignFlipResult(float("nan"), 1.0, 0, 0, True)
    if m <= exact_max:
        t_obs, count = _count_exact(e)
        return SignFlipResult(t_obs, count / 2 ** m, m, 2 ** m, True)
    gen = np.random.default_rng(rng)
    t_obs = float(np.mean(e))
    count, done = 0, 0
    while done < n_monte_carlo:
        size = min(50_000, n_monte_carlo - done)
        signs = gen.choice(np.array([-1.0, 1.0]), size=(size, m))
        count += int((np.abs(signs @ e / m) >= abs(t_obs) - SIGN_FLIP_TOL).sum())
        done += size
    return SignFlipResult(t_obs, (count + 1) / (n_monte_carlo + 1), m, n_monte_carlo, False)


def sign_flip_units(diff: Any, maps: Any, **kwargs: Any) -> SignFlipResult:
    """Sign-flip test from unit-level paired differences and their map labels."""
    return sign_flip_test(map_effects(diff, maps).to_numpy(), **kwargs)


# ---------------------------------------------------------------------------------------------
# Multiplicity
# ---------------------------------------------------------------------------------------------


def holm(pvalues: Any) -> FloatArray:
    """Holm-adjusted p-values within one family (NaN entries are left out and kept NaN)."""
    p = np.asarray(pvalues, dtype=float)
    out = np.full(p.shape, np.nan)
    ok = np.isfinite(p)
    if ok.any():
        out[ok] = multipletests(p[ok], method="holm")[1]
    return out


# ---------------------------------------------------------------------------------------------
# Development campaigns (Exp.1-8): mission-level paired tests
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PairedTest:
    """A paired test on the finite mission-level differences x - y."""

    n: int
    mean_diff: float
    statistic: float
    p_value: float


def paired_differences(x: Any, y: Any) -> FloatArray:
    """The finite differences ``x - y`` of paired arrays."""
    a, b = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if a.shape != b.shape:
        raise ValueError("x and y must be paired (same shape)")
    d = a - b
    return d[np.isfinite(d)]


def wilcoxon_test(x: Any, y: Any) -> PairedTest:
    """Two-sided Wilcoxon signed-rank (zero_method="wilcox"); all-zero differences give p = 1."""
    d = paired_differences(x, y)
    if len(d) == 0:
        return PairedTest(0, float("nan"), float("nan"), float("nan"))
    if not np.any(d != 0):
        return PairedTest(len(d), 0.0, 0.0, 1.0)
    res = stats.wilcoxon(d, zero_method="wilcox", alternative="two-sided")
    return PairedTest(len(d), float(np.mean(d)), float(res.statistic), float(res.pvalue))


def paired_t_test(x: Any, y: Any) -> PairedTest:
    """Paired t-test (sensitivity); constant differences give p = 1 (zero) or 0 (non-zero)."""
    d = paired_differences(x, y)
    if len(d) < 2:
        mean = float(np.mean(d)) if len(d) else float("nan")
        return PairedTest(len(d), mean, float("nan"), float("nan"))
    if np.all(d == d[0]):
        stat = 0.0 if d[0] == 0 else float(np.copysign(np.inf, d[0]))
        return PairedTest(len(d), float(d[0]), stat, 1.0 if d[0] == 0 else 0.0)
    res = stats.ttest_rel(d, np.zeros_like(d))
    return PairedTest(len(d), float(np.mean(d)), float(res.statistic), float(res.pvalue))


def paired_bootstrap_ci(x: Any, y: Any, n_resamples: int = N_PAIRED_BOOTSTRAP,
                        rng: RngLike = 0, level: float = 0.95) -> BootstrapCI:
    """Percentile CI of the mean paired difference by resampling missions (vectorised)."""
    d = paired_differences(x, y)
    if len(d) == 0:
        return BootstrapCI(float("nan"), float("nan"), float("nan"), n_resamples, level)
    idx = np.random.default_rng(rng).integers(0, len(d), size=(n_resamples, len(d)))
    return percentile_ci(d[idx].mean(axis=1), float(np.mean(d)), level)


@dataclass(frozen=True)
class FriedmanResult:
    """Friedman test across k levels with n blocks, and Kendall's W = chi2 / (n (k - 1))."""

    n: int
    k: int
    statistic: float
    p_value: float
    kendall_w: float


def friedman_test(table: Any) -> FriedmanResult:
    """Friedman test on an (n blocks x k levels) table; blocks with a NaN drop out.

    If every block is constant there is nothing to rank: chi2 = 0, p = 1, W = 0.
    """
    t = np.asarray(table, dtype=float)
    t = t[np.all(np.isfinite(t), axis=1)]
    n, k = t.shape
    if k < 3:
        raise ValueError("the Friedman test needs at least 3 levels")
    if n == 0:
        return FriedmanResult(0, k, float("nan"), float("nan"), float("nan"))
    if np.all(t == t[:, :1]):
        return FriedmanResult(n, k, 0.0, 1.0, 0.0)
    res = stats.friedmanchisquare(*t.T)
    chi2 = float(res.statistic)
    return FriedmanResult(n, k, chi2, float(res.pvalue), chi2 / (n * (k - 1)))


# ---------------------------------------------------------------------------------------------
# Clearance non-inferiority (Exp.9)
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class NonInferiority:
    """q-quantile clearance difference (MIRA - b) with its bootstrap CI against a margin."""

    ci: BootstrapCI
    margin: float

    @property
    def noninferior(self) -> bool:
        """True when the lower 95% bound is at or above the margin."""
        return bool(self.ci.low >= self.margin)


def clearance_noninferiority(mira: Any, baseline: Any, maps: Any, families: Any,
                             margin: float = CLEARANCE_MARGIN, q: float = 0.10,
                             n_resamples: int = RESAMPLES, rng: RngLike = 0,
                             roster: Mapping[Any, Any] | None = None) -> NonInferiority:
    """Non-inferiority of MIRA's unit clearances: map-cluster CI of q10(MIRA) - q10(b)."""
    values = np.column_stack([np.asarray(mira, float), np.asarray(baseline, float)])
    ci = cluster_bootstrap(values, maps, families, quantile_diff(q), n_resamples, rng, roster)
    return NonInferiority(ci=ci, margin=margin)
