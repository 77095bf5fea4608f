"""mira.analysis.stats and .inference on hand-checked data and the spec's Exp.9 checks."""

from __future__ import annotations

import itertools

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats as sps
from statsmodels.stats.multitest import multipletests

from mira.analysis import inference as I
from mira.analysis import stats as S
from mira.analysis import verdict as V

# ---------------------------------------------------------------------------------------------
# Builders
# ---------------------------------------------------------------------------------------------

FAMILIES = ("maze", "rooms", "random")

# Exp.9 holdout layout: 3 families x 4 maps x 4 missions = 48 units, 3 seeds. Per family, the
# number of validated seeds of each of the 16 units (map-major order), chosen to give the paper's
# counts: successes MIRA 2/46/48 = 96, PRM 0/34/48 = 82, PRM* 0/41/48 = 89, LE-HG 0/22/48 = 70;
# 3/3 robust MIRA 14+16 = 30, PRM 7+16 = 23, PRM* 11+16 = 27, LE-HG 3+16 = 19.
HOLDOUT = {
    "mira-prm": {"maze": [1, 1] + [0] * 14, "rooms": [2, 2] + [3] * 14, "random": [3] * 16},
    "prm": {"maze": [0] * 16, "rooms": [3] * 7 + [2] * 4 + [1] * 5, "random": [3] * 16},
    "prm-star": {"maze": [0] * 16, "rooms": [3] * 11 + [2] * 3 + [1] * 2, "random": [3] * 16},
    "le-hg-prm": {"maze": [0] * 16, "rooms": [3] * 3 + [1] * 13, "random": [3] * 16},
}
# Mean success times implied by the spec (about 0.030 / 0.023 / 0.043 / 0.17 s).
SUCCESS_TIME = {"mira-prm": 0.030, "prm": 0.023, "prm-star": 0.043, "le-hg-prm": 0.17}


def record(alg: str, map_id: str, mission: int, seed: int, ok: bool, t: float = 1.0,
           family: str = "rooms", **extra: float) -> dict:
    """One run record with the columns the statistics layer reads."""
    return {"experiment": "exp9", "condition": "core", "family": family, "map_id": map_id,
            "mission_id": f"m{mission}", "algorithm": alg, "profile": "default", "seed": seed,
            "validated": ok, "wall_time_s": t, **extra}


def holdout_frame() -> pd.DataFrame:
    """144 runs per algorithm with the paper's success counts; PAR-2 from the run times."""
    rows = []
    for alg, by_family in HOLDOUT.items():
        for fam in FAMILIES:
            for u, n_ok in enumerate(by_family[fam]):
                for seed in range(3):
                    ok = seed < n_ok
                    t = SUCCESS_TIME[alg] if ok else 75.0
                    rows.append(record(alg, f"{fam}_{u // 4}", u % 4, seed, ok, t, fam))
    df = pd.DataFrame(rows)
    df["par2_s"] = S.par2(df["wall_time_s"], df["validated"])
    return df


def cluster_case(maps_per_family: int = 4, missions: int = 4, dyadic: bool = True,
                 seed: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit values (n, 2) with map and family labels; dyadic values make float sums exact."""
    rng = np.random.default_rng(seed)
    maps, fams = [], []
    for fam in FAMILIES:
        for j in range(maps_per_family):
            maps += [f"{fam}_{j}"] * missions
            fams += [fam] * missions
    n = len(maps)
    if dyadic:
        values = rng.integers(1, 400, size=(n, 2)) / 4.0
    else:
        values = rng.gamma(2.0, 3.0, size=(n, 2)) + 0.1
    return values, np.array(maps), np.array(fams)


# ---------------------------------------------------------------------------------------------
# PAR-2, seed-level and robust success
# ---------------------------------------------------------------------------------------------


def test_par2_scores_failures_at_twice_the_deadline():
    # validated -> its time; failed (timed out at 70 s, or early at 3 s) -> 2 x 60 = 120
    got = S.par2([1.5, 70.0, 3.0], [True, False, False])
    np.testing.assert_array_equal(got, [1.5, 120.0, 120.0])
    np.testing.assert_array_equal(S.par2([10.0, 5.0], [False, True], deadline_s=30,
                                         par_factor=3), [90.0, 5.0])


def small_success_frame() -> pd.DataFrame:
    """Units A, B x 3 seeds: MIRA 3/3, 2/3; PRM 3/3 (a tie on A), 0/3; IAPF never succeeds."""
    rows = []
    for alg, n_ok in {"mira-prm": (3, 2), "prm": (3, 0), "iapf": (0, 0)}.items():
        for unit, k in zip("AB", n_ok, strict=True):
            rows += [record(alg, unit, 0, s, s < k) for s in range(3)]
    return pd.DataFrame(rows)


def test_seed_success_and_robust_with_ties_and_no_success_planner():
    df = small_success_frame()
    table = S.seed_success(df).set_index(["map_id", "algorithm"])
    assert table.loc[("A", "mira-prm"), "success"] == 1.0
    assert table.loc[("B", "mira-prm"), "success"] == pytest.approx(2 / 3)
    assert table.loc[("B", "prm"), "n_success"] == 0
    assert (table.xs("iapf", level="algorithm")["success"] == 0).all()

    rob = S.robust_success(df, protocol_k=5)
    assert (rob.k, rob.label, rob.differs_from_protocol) == (3, "3/3", True)
    r = rob.table.set_index(["map_id", "algorithm"])["robust"]
    # MIRA: A robust, B not (2/3); PRM: A robust (tie with MIRA), B not; IAPF: none
    assert r.to_dict() == {("A", "iapf"): 0.0, ("A", "mira-prm"): 1.0, ("A", "prm"): 1.0,
                           ("B", "iapf"): 0.0, ("B", "mira-prm"): 0.0, ("B", "prm"): 0.0}
    assert not S.robust_success(df, protocol_k=3).differs_from_protocol

    # seed-averaged: MIRA (1 + 2/3)/2 = 0.8333, PRM (1 + 0)/2 = 0.5 -> +33.33 pp; IAPF 0 -> 83.33
    pair = S.pair_methods(table.reset_index(), "success", "prm")
    assert S.difference_pp(pair["mira"], pair["baseline"]) == pytest.approx(100 / 3)
    np.testing.assert_allclose(S.advantage(pair, lower_is_better=False), [0.0, 2 / 3])
    pair = S.pair_methods(table.reset_index(), "success", "iapf")
    assert S.difference_pp(pair["mira"], pair["baseline"]) == pytest.approx(250 / 3)
    # robust: MIRA 1/2, PRM 1/2 -> 0 pp
    pair = S.pair_methods(rob.table, "robust", "prm")
    assert S.difference_pp(pair["mira"], pair["baseline"]) == 0.0


def test_robust_success_counts_a_missing_seed_as_failure():
    # unit A has 3 validated seeds, unit B only 2 records (both validated): with k = 3, B fails
    df = pd.DataFrame([record("prm", "A", 0, s, True) for s in range(3)]
                      + [record("prm", "B", 0, s, True) for s in range(2)])
    rob = S.robust_success(df)
    assert rob.k == 3
    assert rob.table.set_index("map_id")["robust"].to_dict() == {"A": 1.0, "B": 0.0}


def test_duplicate_records_are_rejected():
    df = pd.DataFrame([record("prm", "A", 0, 0, True), record("prm", "A", 0, 0, False)])
    with pytest.raises(ValueError, match="duplicate"):
        S.seed_success(df)


# ---------------------------------------------------------------------------------------------
# Pairing and effects
# ---------------------------------------------------------------------------------------------


def test_common_success_pairing_is_exact_by_seed_and_drops_units_without_any():
    rows = [
        # U1: both validated on seeds 0 and 2 (MIRA fails seed 1) -> PRM median(4, 8) = 6,
        #     MIRA median(1, 3) = 2
        record("mira-prm", "U1", 0, 0, True, 1.0), record("prm", "U1", 0, 0, True, 4.0),
        record("mira-prm", "U1", 0, 1, False, 60.0), record("prm", "U1", 0, 1, True, 100.0),
        record("mira-prm", "U1", 0, 2, True, 3.0), record("prm", "U1", 0, 2, True, 8.0),
        # U2: MIRA validated on 0, 1; PRM only on 2 -> no common seed -> dropped
        record("mira-prm", "U2", 0, 0, True, 1.0), record("prm", "U2", 0, 0, False, 9.0),
        record("mira-prm", "U2", 0, 1, True, 1.0), record("prm", "U2", 0, 1, False, 9.0),
        record("mira-prm", "U2", 0, 2, False, 1.0), record("prm", "U2", 0, 2, True, 9.0),
        # U3: all three common -> PRM median(2, 5, 3) = 3, MIRA median(1, 2, 9) = 2
        record("mira-prm", "U3", 0, 0, True, 1.0), record("prm", "U3", 0, 0, True, 2.0),
        record("mira-prm", "U3", 0, 1, True, 2.0), record("prm", "U3", 0, 1, True, 5.0),
        record("mira-prm", "U3", 0, 2, True, 9.0), record("prm", "U3", 0, 2, True, 3.0),
        # another baseline on U1 must not leak in
        record("prm-star", "U1", 0, 0, True, 50.0),
    ]
    pairs = S.common_success_pairs(pd.DataFrame(rows), "prm", "wall_time_s")
    assert pairs["map_id"].tolist() == ["U1", "U3"]
    assert pairs["n_seeds"].tolist() == [2, 3]
    assert pairs["baseline"].tolist() == [6.0, 3.0]
    assert pairs["mira"].tolist() == [2.0, 2.0]
    # ratio of means: 100 (4.5 - 2) / 4.5 = 55.56; map-level differences 4 and 1
    assert S.relative_effect(pairs["baseline"], pairs["mira"]) == pytest.approx(500 / 9)
    np.testing.assert_array_equal(S.advantage(pairs, lower_is_better=True), [4.0, 1.0])


def test_common_success_pairing_with_a_never_validated_baseline_is_empty():
    rows = [record("mira-prm", "U1", 0, 0, True), record("iapf", "U1", 0, 0, False)]
    pairs = S.common_success_pairs(pd.DataFrame(rows), "iapf", "wall_time_s")
    assert len(pairs) == 0
    assert {"baseline", "mira", "n_seeds"} <= set(pairs.columns)


def test_unit_mean_finite_validated_and_all_seed_requirements():
    rows = [record("prm", "A", 0, 0, True, 1.0, path_length=10.0),
            record("prm", "A", 0, 1, True, 3.0, path_length=np.nan),
            record("prm", "A", 0, 2, False, 60.0, path_length=20.0),
            record("prm", "B", 0, 0, True, 2.0, path_length=4.0)]
    df = pd.DataFrame(rows)
    all_runs = S.unit_mean(df, "wall_time_s").set_index("map_id")["wall_time_s"]
    assert all_runs.to_dict() == {"A": pytest.approx(64 / 3), "B": 2.0}
    ok = S.unit_mean(df, "wall_time_s", validated_only=True).set_index("map_id")
    assert ok["wall_time_s"].to_dict() == {"A": 2.0, "B": 2.0}
    # path length A: finite and validated only on seed 0 -> 10; with all seeds required -> NaN
    pl = S.unit_mean(df, "path_length", validated_only=True).set_index("map_id")["path_length"]
    assert pl.to_dict() == {"A": 10.0, "B": 4.0}
    strict = S.unit_mean(df, "path_length", validated_only=True, require_all_seeds=True)
    assert np.isnan(strict.set_index("map_id").loc["A", "path_length"])


def test_relative_effect_is_a_ratio_of_means_not_a_mean_of_ratios():
    # means 5 and 4.75 -> 100 * 0.25 / 5 = 5 %, while the per-unit effects 50 % and 0 % average 25
    assert S.relative_effect([1.0, 9.0], [0.5, 9.0]) == pytest.approx(5.0)
    assert S.relative_effect([2.0, 4.0], [1.0, 2.0]) == pytest.approx(50.0)
    with pytest.raises(ValueError):
        S.relative_effect([1.0, 2.0], [1.0])


# ---------------------------------------------------------------------------------------------
# Spec consistency checks [INF] (experiments.md section 4)
# ---------------------------------------------------------------------------------------------


def test_spec_success_and_robust_differences():
    df = holdout_frame()
    succ = S.seed_success(df)
    n_ok = succ.groupby("algorithm")["n_success"].sum().to_dict()
    assert n_ok == {"mira-prm": 96, "prm": 82, "prm-star": 89, "le-hg-prm": 70}
    rob = S.robust_success(df, protocol_k=5)
    assert rob.label == "3/3" and rob.differs_from_protocol
    assert rob.table.groupby("algorithm")["robust"].sum().to_dict() == {
        "mira-prm": 30, "prm": 23, "prm-star": 27, "le-hg-prm": 19}
    # success: (96-82)/144 = 9.72, 7/144 = 4.86, 26/144 = 18.06 pp;
    # robust: 7/48 = 14.58, 3/48 = 6.25, 11/48 = 22.92 pp
    expected = {"prm": (9.72, 14.58), "prm-star": (4.86, 6.25), "le-hg-prm": (18.06, 22.92)}
    for base, (d_succ, d_rob) in expected.items():
        p = S.pair_methods(succ, "success", base)
        assert len(p) == 48
        assert round(S.difference_pp(p["mira"], p["baseline"]), 2) == d_succ
        p = S.pair_methods(rob.table, "robust", base)
        assert round(S.difference_pp(p["mira"], p["baseline"]), 2) == d_rob


def test_spec_par2_effects_are_ratios_of_means():
    # straight from the reported means: 100 (51.68 - 40.02) / 51.68 = 22.56, etc.
    assert round(S.relative_effect([51.68], [40.02]), 2) == 22.56
    assert round(S.relative_effect([45.86], [40.02]), 2) == 12.73
    assert round(S.relative_effect([61.75], [40.02]), 2) == 35.19
    # from runs: MIRA (48 x 120 + 96 x 0.030) / 144 = 40.02; PRM (62 x 120 + 82 x 0.023) / 144
    # = 51.68; all 48 units and every seed are used
    df = holdout_frame()
    means = S.unit_mean(df, "par2_s")
    assert means.groupby("algorithm")["par2_s"].mean().round(2).to_dict() == {
        "mira-prm": 40.02, "prm": 51.68, "prm-star": 45.86, "le-hg-prm": 61.75}
    for base, e in {"prm": 22.56, "prm-star": 12.73, "le-hg-prm": 35.19}.items():
        p = S.pair_methods(means, "par2_s", base)
        assert len(p) == 48
        assert round(S.relative_effect(p["baseline"], p["mira"]), 2) == e
    p = S.pair_methods(means, "par2_s", "prm")
    ci = I.cluster_bootstrap(p[["baseline", "mira"]], p["map_id"], p["family"], "ratio_effect",
                             n_resamples=2000)
    assert round(ci.estimate, 2) == 22.56
    assert ci.low <= ci.estimate <= ci.high


def effects_with_count(m: int, count: int) -> np.ndarray:
    """Map-level effects over m maps where exactly `count` sign vectors reach |T_obs|."""
    if count == 2:  # all positive, distinct: only +s and -s attain the maximum |sum|
        return np.arange(1.0, m + 1)
    assert (m, count) == (8, 8)
    # 5 x 10 + (1 + 1 - 1) = 51; the last three signs must give s6 + s7 - s8 >= 1: (+++),
    # (++-), (+--), (-+-) -> 4 vectors, x 2 for the mirrored ones = 8
    return np.array([10.0] * 5 + [1.0, 1.0, -1.0])


@pytest.mark.parametrize(("m", "count", "holm3"), [
    (8, 2, 0.0234375),   # common-success time: 3 x 2/256 (maze maps have no effect)
    (5, 2, 0.1875),      # 3 x 2/32
    (9, 2, 0.01171875),  # PAR-2: 3 x 2/512 (9 maps with a non-zero difference)
    (8, 8, 0.09375),     # path length: 3 x 8/256
])
def test_spec_exact_sign_flip_p_values_and_holm(m, count, holm3):
    e = effects_with_count(m, count)
    res = I.sign_flip_test(e)
    assert res.exact and res.n_maps == m and res.n_sign_vectors == 2 ** m
    assert res.p_value == count / 2 ** m
    assert res.statistic == pytest.approx(e.mean())
    # brute force over all sign vectors
    signs = np.array(list(itertools.product([-1.0, 1.0], repeat=m)))
    assert int((np.abs(signs @ e / m) >= abs(e.mean()) - 1e-12).sum()) == count
    # Holm of three equal p-values is 3 x p
    np.testing.assert_allclose(I.holm([res.p_value] * 3), [holm3] * 3, rtol=1e-12)
    # maps with a zero effect (e.g. all 12 maps enumerated) leave p unchanged
    assert I.sign_flip_test(np.r_[e, np.zeros(12 - m)]).p_value == pytest.approx(res.p_value)


def test_sign_flip_units_drops_maps_without_a_defined_effect():
    # 3 maps x 2 units; maze_0 has no common success (NaN) -> M = 2 effects (1.5 and 3)
    diff = [np.nan, np.nan, 1.0, 2.0, 3.0, np.nan]
    maps = ["maze_0", "maze_0", "rooms_0", "rooms_0", "random_0", "random_0"]
    eff = I.map_effects(diff, maps)
    assert eff.to_dict() == {"random_0": 3.0, "rooms_0": 1.5}
    res = I.sign_flip_units(diff, maps)
    assert (res.n_maps, res.p_value, res.statistic) == (2, 0.5, 2.25)
    assert I.sign_flip_test([np.nan]).p_value == 1.0


@given(st.lists(st.floats(-5, 5, allow_nan=False), min_size=1, max_size=10))
def test_sign_flip_exact_matches_brute_force(effects):
    e = np.array(effects)
    signs = np.array(list(itertools.product([-1.0, 1.0], repeat=len(e))))
    t_obs = abs(np.mean(e))
    # boundary cases within 1e-12 may count either way under rounding; compare away from them
    t_all = np.abs(signs @ e / len(e))
    if np.any(np.abs(t_all - (t_obs - 1e-12)) < 1e-9):
        return
    expected = (t_all >= t_obs - 1e-12).sum() / 2 ** len(e)
    assert I.sign_flip_test(e).p_value == expected


def test_sign_flip_monte_carlo_agrees_with_exact_for_many_maps():
    e = np.random.default_rng(3).normal(0.3, 1.0, size=21)
    exact = I.sign_flip_test(e, exact_max=21)
    mc = I.sign_flip_test(e, exact_max=20, n_monte_carlo=40_000, rng=5)
    assert exact.exact and not mc.exact and mc.n_sign_vectors == 40_000
    assert mc.p_value == pytest.approx(exact.p_value, abs=0.01)
    assert mc == I.sign_flip_test(e, exact_max=20, n_monte_carlo=40_000, rng=5)


# ---------------------------------------------------------------------------------------------
# Map-cluster bootstrap
# ---------------------------------------------------------------------------------------------


def test_draw_map_counts_resamples_maps_within_each_family():
    _, maps, fams = cluster_case()
    clusters = I.map_clusters(maps, fams)
    counts = I.draw_map_counts(clusters, 1000, np.random.default_rng(0))
    assert counts.shape == (1000, 12)
    for fam in FAMILIES:
        assert (counts[:, clusters.families == fam].sum(axis=1) == 4).all()


@pytest.mark.parametrize("estimator", ["mean", "diff", "ratio_effect", "q10_diff"])
def test_fast_cluster_bootstrap_equals_slow_loop_on_the_same_draws(estimator):
    values, maps, fams = cluster_case()  # 3 families x 4 maps x 4 missions, dyadic values
    v = values[:, :1] if estimator == "mean" else values
    clusters = I.map_clusters(maps, fams)
    counts = I.draw_map_counts(clusters, 400, np.random.default_rng(7))
    fast = I.cluster_replicates(v, clusters, counts, estimator)
    slow = I.cluster_replicates_slow(v, clusters, counts, estimator)
    np.testing.assert_array_equal(fast, slow)  # exact: dyadic sums do not round
    ci_fast = I.cluster_bootstrap(v, maps, fams, estimator, n_resamples=400, rng=11)
    assert ci_fast == I.cluster_bootstrap_slow(v, maps, fams, estimator, n_resamples=400, rng=11)
    assert ci_fast.low <= ci_fast.estimate <= ci_fast.high
    # general floats: equal up to summation order
    values, maps, fams = cluster_case(dyadic=False)
    v = values[:, :1] if estimator == "mean" else values
    np.testing.assert_allclose(I.cluster_replicates(v, clusters, counts, estimator),
                               I.cluster_replicates_slow(v, clusters, counts, estimator),
                               rtol=1e-12, atol=1e-12)


def test_cluster_bootstrap_with_one_map_per_family_collapses_to_a_point():
    values, maps, fams = cluster_case(maps_per_family=1)
    for estimator in ("diff", "ratio_effect", "q10_diff"):
        ci = I.cluster_bootstrap(values, maps, fams, estimator, n_resamples=300)
        slow = I.cluster_bootstrap_slow(values, maps, fams, estimator, n_resamples=300)
        assert ci == slow
        assert ci.low == ci.estimate == ci.high


def test_cluster_bootstrap_hand_checked_two_maps():
    # one family, map a = units (1, 1), map b = units (3, 3): resample means aa -> 1, ab -> 2,
    # bb -> 3 with probabilities 1/4, 1/2, 1/4; the 95 % CI is therefore [1, 3]
    reps = I.cluster_replicates([1.0, 1.0, 3.0, 3.0], I.map_clusters(list("aabb"), ["f"] * 4),
                                I.draw_map_counts(I.map_clusters(list("aabb"), ["f"] * 4),
                                                  4000, np.random.default_rng(0)))
    assert set(np.unique(reps)) == {1.0, 2.0, 3.0}
    assert np.mean(reps == 2.0) == pytest.approx(0.5, abs=0.03)
    ci = I.cluster_bootstrap([1.0, 1.0, 3.0, 3.0], list("aabb"), ["f"] * 4, n_resamples=4000)
    assert (ci.estimate, ci.low, ci.high) == (2.0, 1.0, 3.0)


def test_cluster_bootstrap_roster_map_without_units_is_drawn_as_empty():
    # rooms_3 has no included unit but is part of the family: drawing it carries nothing
    values, maps, fams = cluster_case()
    keep = maps != "rooms_3"
    roster = dict(zip(maps, fams, strict=True))
    clusters = I.map_clusters(maps[keep], fams[keep], roster)
    assert clusters.n_maps == 12
    counts = I.draw_map_counts(clusters, 300, np.random.default_rng(2))
    for estimator in ("diff", "ratio_effect", "q10_diff"):
        np.testing.assert_array_equal(
            I.cluster_replicates(values[keep], clusters, counts, estimator),
            I.cluster_replicates_slow(values[keep], clusters, counts, estimator))
    with pytest.raises(ValueError, match="two families"):
        I.map_clusters(["a", "a"], ["maze", "rooms"])


def test_clearance_noninferiority():
    values, maps, fams = cluster_case(dyadic=False)
    same = I.clearance_noninferiority(values[:, 0], values[:, 0], maps, fams, n_resamples=500)
    assert same.ci.estimate == 0.0 and same.noninferior
    worse = I.clearance_noninferiority(values[:, 0] - 2.0, values[:, 0], maps, fams,
                                       n_resamples=500)
    assert worse.ci.high == pytest.approx(-2.0) and not worse.noninferior


# ---------------------------------------------------------------------------------------------
# Holm
# ---------------------------------------------------------------------------------------------


def test_holm_hand_checked():
    # sorted 0.01, 0.03, 0.04 -> 3 x 0.01 = 0.03, 2 x 0.03 = 0.06, max(0.06, 1 x 0.04) = 0.06
    np.testing.assert_allclose(I.holm([0.01, 0.04, 0.03]), [0.03, 0.06, 0.06])
    out = I.holm([0.2, np.nan, 0.3])
    assert np.isnan(out[1])
    np.testing.assert_allclose(out[[0, 2]], [0.4, 0.4])
    assert I.holm([]).shape == (0,)


@settings(max_examples=25)  # statsmodels' Holm runs gc.collect() on every call (slow here)
@given(st.lists(st.floats(0, 1, allow_nan=False), min_size=1, max_size=25))
def test_holm_matches_statsmodels(pvalues):
    got = I.holm(pvalues)
    np.testing.assert_array_equal(got, multipletests(pvalues, method="holm")[1])
    # independent step-down: sorted p_(i) x (m - i), running maximum, capped at 1
    p = np.asarray(pvalues)
    order = np.argsort(p, kind="mergesort")
    stepped = np.minimum(np.maximum.accumulate(p[order] * np.arange(len(p), 0, -1)), 1.0)
    np.testing.assert_allclose(got[order], stepped, rtol=1e-15)


# ---------------------------------------------------------------------------------------------
# Development campaigns (Exp.1-8)
# ---------------------------------------------------------------------------------------------


def test_paired_tests_on_all_equal_pairs_do_not_crash():
    x = [0.5, 0.7, 0.9, 1.1]
    w = I.wilcoxon_test(x, x)
    assert (w.n, w.mean_diff, w.p_value) == (4, 0.0, 1.0)
    assert I.paired_t_test(x, x).p_value == 1.0
    ci = I.paired_bootstrap_ci(x, x)
    assert (ci.estimate, ci.low, ci.high) == (0.0, 0.0, 0.0)


def test_wilcoxon_and_t_hand_checked():
    # d = 1..5: all ranks positive; exact two-sided p = 2 / 2^5 = 0.0625
    x = np.array([2.0, 4.0, 6.0, 8.0, 10.0])
    y = x - np.arange(1.0, 6.0)
    w = I.wilcoxon_test(x, y)
    assert w.p_value == pytest.approx(0.0625) and w.mean_diff == 3.0
    # zeros are dropped (zero_method="wilcox"), NaN pairs too
    w0 = I.wilcoxon_test(np.r_[x, 1.0, np.nan], np.r_[y, 1.0, 2.0])
    assert w0.p_value == pytest.approx(0.0625) and w0.n == 6
    # d = 1, 2, 3: mean 2, sd 1, t = 2 / (1 / sqrt 3) = 3.4641, df = 2
    t = I.paired_t_test([1.0, 2.0, 3.0], [0.0, 0.0, 0.0])
    assert t.statistic == pytest.approx(2 * np.sqrt(3))
    assert t.p_value == pytest.approx(2 * sps.t.sf(2 * np.sqrt(3), 2))
    assert I.paired_t_test([2.0, 3.0], [1.0, 2.0]).p_value == 0.0  # constant non-zero shift


def test_paired_bootstrap_ci_hand_checked():
    # d = (0, 1): resample means 0, 0.5, 1 with probabilities 1/4, 1/2, 1/4 -> CI [0, 1]
    ci = I.paired_bootstrap_ci([0.0, 1.0], [0.0, 0.0], n_resamples=10_000)
    assert (ci.estimate, ci.low, ci.high, ci.n_resamples) == (0.5, 0.0, 1.0, 10_000)
    d = np.random.default_rng(4).normal(1.0, 1.0, 40)
    ci = I.paired_bootstrap_ci(d, np.zeros(40), rng=9)
    se = d.std(ddof=1) / np.sqrt(40)
    assert ci.low == pytest.approx(d.mean() - 1.96 * se, abs=0.1)
    assert ci.high == pytest.approx(d.mean() + 1.96 * se, abs=0.1)


def test_friedman_and_kendalls_w():
    # perfectly concordant: ranks (1, 2, 3) in every block -> chi2 = n (k - 1) = 8, W = 1,
    # p = exp(-8 / 2) for 2 degrees of freedom
    table = np.array([[1.0, 2.0, 3.0], [0.1, 0.5, 0.7], [5.0, 6.0, 9.0], [2.0, 3.0, 4.0]])
    res = I.friedman_test(table)
    assert (res.n, res.k) == (4, 3)
    assert res.statistic == pytest.approx(8.0)
    assert res.kendall_w == pytest.approx(1.0)
    assert res.p_value == pytest.approx(np.exp(-4.0))
    # ranks (1,2,3), (1,3,2), (2,1,3): rank sums 4, 6, 8 -> chi2 = 12/(3*3*4) * 116 - 36 = 8/3,
    # W = (8/3) / (3 * 2) = 4/9; a NaN block drops out
    table = np.array([[1.0, 2.0, 3.0], [1.0, 3.0, 2.0], [2.0, 1.0, 3.0], [np.nan, 1.0, 2.0]])
    res = I.friedman_test(table)
    assert res.n == 3
    assert res.statistic == pytest.approx(8 / 3)
    assert res.kendall_w == pytest.approx(4 / 9)
    flat = I.friedman_test(np.ones((4, 5)))
    assert (flat.statistic, flat.p_value, flat.kendall_w) == (0.0, 1.0, 0.0)
    with pytest.raises(ValueError):
        I.friedman_test(np.ones((4, 2)))


# ---------------------------------------------------------------------------------------------
# Verdicts (mira.analysis.verdict): the one rule behind every interpretation column
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("m", range(1, 9))
def test_smallest_p_is_what_the_exact_sign_flip_and_wilcoxon_reach(m):
    # the most extreme data (every item favours the same side, distinct magnitudes) give the
    # smallest attainable two-sided p of both exact tests: 2 / 2^m
    effects = np.arange(1.0, m + 1.0)
    assert V.smallest_p(m) == 2 / 2 ** m
    assert I.sign_flip_test(effects).p_value == pytest.approx(V.smallest_p(m))
    wil = sps.wilcoxon(effects, method="exact")
    assert wil.pvalue == pytest.approx(V.smallest_p(m))
    assert (V.smallest_p(m) < V.ALPHA) == (m >= 6)
    assert V.smallest_p(0) == 1.0 and V.largest_untestable() == 5


# (low, high, p_holm, units, items) -> the reading; "M" is the baseline of each case
VERDICTS = [
    # significant: adjusted p below 0.05 and the CI on one side of 0
    ((1.0, 3.0, 0.01, 12, 6), "favours MIRA-PRM"),
    ((-3.0, -1.0, 0.0499, 48, 12), "favours PRM"),
    # the CI excludes 0 but the adjusted p does not reach 0.05 (0.05 itself does not)
    ((1.0, 3.0, 0.199, 48, 12), "favourable estimate for MIRA-PRM, not significant"),
    ((-3.0, -1.0, 0.05, 48, 12), "favourable estimate for PRM, not significant"),
    ((-3.0, -1.0, np.nan, 48, 12), "favourable estimate for PRM, not significant"),
    # otherwise: the CI covers or touches 0, even with a small p
    ((-1.0, 3.0, 0.2, 48, 12), "no clear difference"),
    ((0.0, 3.0, 0.001, 48, 12), "no clear difference"),
    ((0.0, 0.0, 1.0, 12, 6), "no clear difference"),
    # not testable by maps: 5 maps cannot reach p < 0.05 (2/32), 6 can (2/64)
    ((1.0, 3.0, 0.01, 40, 5), "not testable with 5 maps"),
    ((-3.0, -1.0, 1.0, 8, 4), "not testable with 4 maps"),
    ((1.0, 3.0, 0.01, 40, 6), "favours MIRA-PRM"),
    # not testable by units: fewer than 3 units, whatever the CI (one unit: CI [x, x], p = 1)
    ((-100.0, -100.0, 1.0, 1, 1), "not testable with 1 unit"),
    ((1.0, 3.0, 0.01, 2, 20), "not testable with 2 units"),
    ((np.nan, np.nan, np.nan, 0, 0), "not testable with 0 units"),
    # testable but the CI is undefined
    ((np.nan, np.nan, 0.01, 12, 6), "not estimable"),
]


@pytest.mark.parametrize(("case", "want"), VERDICTS)
def test_verdict_rule_every_branch(case, want):
    low, high, p, units, items = case
    got = V.verdict(low, high, p, units, items, V.SIGN_FLIP, positive="MIRA-PRM",
                    negative="PRM")
    assert got == want


def test_verdict_wilcoxon_counts_missions():
    assert V.verdict(-2.0, -1.0, 0.2, 5, 5, V.WILCOXON, "A", "B", unit="mission") == \
        "not testable with 5 missions"
    assert V.verdict(-2.0, -1.0, 0.01, 2, 2, V.WILCOXON, "A", "B", unit="mission") == \
        "not testable with 2 missions"
    assert V.verdict(-2.0, -1.0, 0.01, 6, 6, V.WILCOXON, "A", "B", unit="mission") == \
        "favours B"


def test_rule_note_states_the_thresholds():
    note = V.rule_note("p_holm", V.SIGN_FLIP)
    assert note.startswith("interpretation: 'favours X' when p_holm (Holm-adjusted) < 0.05")
    assert "'favourable estimate for X, not significant'" in note
    assert "'no clear difference' otherwise" in note
    assert "fewer than 3 units" in note
    assert "sign-flip test over M maps" in note and "2/2^M, so M <= 5" in note
    wil = V.rule_note("p_wilcoxon_holm", V.WILCOXON, unit="mission")
    assert "p_wilcoxon_holm (Holm-adjusted)" in wil and "2/2^n, so n <= 5" in wil
    assert "fewer than 3 missions" in wil
