"""Development-campaign analyses (Exp.1, 2, 5, 6, 8) on synthetic records with known answers.

Exp.1: 2 target counts x 6 missions x 2 seeds, MIRA-PRM and PRM. MIRA validates everything
(time 0.05 + 0.001 m + 0.0001 s, ratio 1.01 + 0.001 m); PRM fails seed 1 of mission 0 at
targets-2 (its seed 0 has ratio 2.0, which must not enter the complete-seed ratio), otherwise
time 0.03 + 0.003 m + 0.0002 s, ratio 1.05 + 0.002 m.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from scipy import stats
from statsmodels.stats.multitest import multipletests

from mira.analysis import verdict as V
from mira.analysis.analyze import analysis_names, analyze
from mira.campaign.spec import Protocol
from mira.errors import InputError
from mira.studies.paper import development as D
from mira.studies.paper import published_dev as P
from mira.studies.paper.exp8 import from_label, from_overrides

PROTOCOL = Protocol(deadline_s=60.0, par_factor=2.0, resamples=200)


def row(experiment: str, condition: str, mission: int, alg: str, seed: int, **fields) -> dict:
    """One synthetic record (a bottleneck map unless ``map_id`` is given)."""
    rec = {"run_key": f"{experiment}|{condition}|{mission}|{alg}|{fields.get('profile', '')}|"
                      f"{seed}",
           "experiment": experiment, "condition": condition, "family": "bottleneck",
           "map_id": "bottleneck-s0", "mission_id": f"m{mission}", "algorithm": alg,
           "profile": "default", "seed": seed, "validated": True, "overrides": "{}"}
    rec.update(fields)
    return rec


def by_name(result) -> dict:
    """The result's tables by name."""
    return {t.name: t for t in result.tables}


# ------------------------------------------------------------------------------- Exp.1


def exp1_outcome(alg: str, cond: str, m: int, s: int) -> tuple[bool, float, float]:
    """(validated, time, ratio) of one Exp.1 run."""
    if alg == "mira-prm":
        return True, 0.05 + 0.001 * m + 0.0001 * s, 1.01 + 0.001 * m
    if (cond, m) == ("targets-2", 0):
        return (True, 0.03, 2.0) if s == 0 else (False, 5.0, float("nan"))
    return True, 0.03 + 0.003 * m + 0.0002 * s, 1.05 + 0.002 * m


def exp1_records(missions: int = 6,
                 conditions: tuple[str, ...] = ("targets-2", "targets-4")) -> pd.DataFrame:
    """The synthetic Exp.1 records."""
    rows = []
    for cond in conditions:
        for m in range(missions):
            for alg in ("mira-prm", "prm"):
                for s in range(2):
                    ok, t, ratio = exp1_outcome(alg, cond, m, s)
                    rows.append(row("exp1", cond, m, alg, s, validated=ok, wall_time_s=t,
                                    ref_ratio=ratio, n_targets=int(cond[-1]),
                                    nodes_added=10 + s if alg == "mira-prm" else 0,
                                    collision_checks=100 if alg == "mira-prm" else 200 + 10 * s))
    return pd.DataFrame(rows)


@pytest.fixture(scope="module")
def exp1(tmp_path_factory):
    """One Exp.1 analysis of the synthetic records."""
    df = exp1_records()
    return analyze("exp1", df, PROTOCOL, tmp_path_factory.mktemp("exp1"),
                   expected_keys=list(df["run_key"]))


def exp1_unit_times(alg: str, cond: str) -> np.ndarray:
    """Per-mission mean time over the validated seeds."""
    out = []
    for m in range(6):
        runs = [exp1_outcome(alg, cond, m, s) for s in range(2)]
        out.append(np.mean([t for ok, t, _ in runs if ok]))
    return np.array(out)


def test_exp1_table_values(exp1):
    t = by_name(exp1)["exp1_scaling"].frame.set_index(["condition", "algorithm"])
    assert list(t.index.get_level_values(0)) == ["targets-2"] * 2 + ["targets-4"] * 2
    mira, prm = t.loc[("targets-2", "MIRA-PRM")], t.loc[("targets-2", "PRM")]
    assert mira["success_pct"] == pytest.approx(100.0)
    assert mira["time_s"] == pytest.approx(0.05 + 0.0025 + 0.00005)
    assert mira["ratio"] == pytest.approx(1.0125)
    assert mira["nodes_added"] == pytest.approx(10.5)
    assert mira["targets"] == 2
    assert prm["success_pct"] == pytest.approx(100 * 11 / 12)
    assert prm["robust_pct"] == pytest.approx(100 * 5 / 6)
    assert prm["time_s"] == pytest.approx(exp1_unit_times("prm", "targets-2").mean())
    assert prm["ratio"] == pytest.approx(1.05 + 0.002 * 3)       # missions 1-5 only
    assert prm["ratio_units"] == 5
    assert prm["collision_checks"] == pytest.approx(205.0)        # failures count here
    assert t.loc[("targets-4", "PRM"), "robust_pct"] == pytest.approx(100.0)


def test_exp1_wilcoxon_against_scipy(exp1):
    pw = by_name(exp1)["exp1_pairwise"].frame
    time = pw[pw["endpoint"] == D.TIME_EP.label].set_index("condition")
    x, y = exp1_unit_times("mira-prm", "targets-2"), exp1_unit_times("prm", "targets-2")
    want = stats.wilcoxon(x - y, zero_method="wilcox").pvalue
    got = time.loc["targets-2"]
    assert got["n"] == 6
    assert got["diff"] == pytest.approx(np.mean(x - y))
    assert got["p_wilcoxon"] == pytest.approx(want)
    assert got["p_t"] == pytest.approx(stats.ttest_rel(x, y).pvalue)
    assert got["ci_low"] <= got["diff"] <= got["ci_high"]
    holm = multipletests(time["p_wilcoxon"].to_numpy(float), method="holm")[1]
    assert time["p_wilcoxon_holm"].to_numpy(float) == pytest.approx(holm)
    ratio = pw[pw["endpoint"] == D.RATIO_EP.label].set_index("condition")
    assert ratio.loc["targets-2", "n"] == 5                       # complete-seed missions


def test_exp1_interpretation_follows_the_holm_p(exp1):
    pw = by_name(exp1)["exp1_pairwise"].frame
    pick = pw.set_index(["endpoint", "condition"])
    # time: MIRA-PRM is slower on all 6 missions (diff > 0, lower is better): exact Wilcoxon
    # p = 2/64 per condition, Holm over the 2 conditions 2 x 2/64 -> not significant
    t4 = pick.loc[(D.TIME_EP.label, "targets-4")]
    assert t4["n"] == 6 and t4["ci_low"] > 0
    assert t4["p_wilcoxon"] == pytest.approx(2 / 64)
    assert t4["p_wilcoxon_holm"] == pytest.approx(2 * 2 / 64)
    assert t4["interpretation"] == "favourable estimate for PRM, not significant"
    # ratio at targets-4: MIRA-PRM lower on all 6 missions -> the estimate favours it
    r4 = pick.loc[(D.RATIO_EP.label, "targets-4")]
    assert r4["n"] == 6 and r4["ci_high"] < 0 and r4["p_wilcoxon_holm"] >= 0.05
    assert r4["interpretation"] == "favourable estimate for MIRA-PRM, not significant"
    # ratio at targets-2: 5 complete-seed missions cannot reach p < 0.05 (2/32), whatever the CI
    r2 = pick.loc[(D.RATIO_EP.label, "targets-2")]
    assert r2["n"] == 5 and r2["ci_high"] < 0
    assert r2["interpretation"] == "not testable with 5 missions"
    notes = by_name(exp1)["exp1_pairwise"].notes
    assert V.rule_note("p_wilcoxon_holm", V.WILCOXON, unit="mission") in notes


def test_exp1_interpretation_significant_with_eight_missions(tmp_path):
    # one condition of 8 missions: exact Wilcoxon p = 2/256, a Holm family of one row
    res = analyze("exp1", exp1_records(8, ("targets-4",)), PROTOCOL, tmp_path)
    pick = by_name(res)["exp1_pairwise"].frame.set_index("endpoint")
    time, ratio = pick.loc[D.TIME_EP.label], pick.loc[D.RATIO_EP.label]
    assert time["n"] == 8 and time["ci_low"] > 0
    assert time["p_wilcoxon_holm"] == pytest.approx(2 / 256)
    assert time["interpretation"] == "favours PRM"                # faster
    assert ratio["n"] == 8 and ratio["ci_high"] < 0
    assert ratio["p_wilcoxon_holm"] == pytest.approx(2 / 256)
    assert ratio["interpretation"] == "favours MIRA-PRM"          # shorter paths


def test_exp1_files_and_notes(exp1):
    names = {p.name for p in exp1.files}
    for table in ("exp1_scaling", "exp1_pairwise", "paper_vs_ours"):
        assert {f"{table}.md", f"{table}.csv", f"{table}.tex"} <= names
    assert "time_vs_targets.png" in names
    assert all(p.stat().st_size > 0 for p in exp1.files)
    notes = by_name(exp1)["exp1_scaling"].notes
    assert notes[0] == "records used: 48 of 48 expected"
    assert any("targets-6, targets-8" in n for n in notes)        # absent conditions named
    paper = by_name(exp1)["paper_vs_ours"].frame
    hit = paper[(paper["item"] == "time s") & (paper["scope"] == "targets-2")
                & (paper["algorithm"] == "MIRA-PRM")]
    assert hit["ours"].iloc[0] == pytest.approx(0.05255)
    assert hit["paper"].iloc[0] == pytest.approx(0.05699)


def test_exp1_deterministic(tmp_path):
    df = exp1_records()
    a = analyze("exp1", df, PROTOCOL, tmp_path / "a", seed=3)
    b = analyze("exp1", df.sample(frac=1.0, random_state=1), PROTOCOL, tmp_path / "b", seed=3)
    for pa, pb in zip(a.files, b.files, strict=True):
        assert pa.name == pb.name
        assert pa.read_bytes() == pb.read_bytes(), pa.name


def test_incomplete_records_are_stated(tmp_path):
    df = exp1_records()
    keys = [*df["run_key"], "missing-1", "missing-2"]
    with pytest.raises(InputError):
        analyze("exp1", df, PROTOCOL, tmp_path / "x", expected_keys=keys)
    res = analyze("exp1", df, PROTOCOL, tmp_path / "y", expected_keys=keys,
                  allow_incomplete=True)
    assert res.records_missing == 2
    note = by_name(res)["exp1_scaling"].notes[0]
    assert note.startswith("records used: 48 of 50 expected") and "INCOMPLETE" in note


def test_dispatch():
    for name in ("exp1", "exp2", "exp3", "exp4", "exp5", "exp6", "exp8", "smoke-exp2",
                 "smoke-exp5", "smoke-exp8"):
        assert name in analysis_names()


# ------------------------------------------------------------------------------- Exp.2


def exp2_records() -> pd.DataFrame:
    """2 missions x 2 seeds x {MIRA, PRM}, 4 queries (2 epochs of 2)."""
    rows = []
    for m in range(2):
        for s in range(2):
            rows.append(row("exp2", "patrol-n70", m, "mira-prm", s, wall_time_s=0.1 + 0.01 * m,
                            epochs=2, leg_success=[True] * 4, leg_length=[11.0, 10, 10, 10],
                            leg_reference_length=[10.0, 10, 10, 10],
                            leg_nodes_added=[m + s, 1, 0, 0], leg_time_s=[0.01] * 4,
                            nodes_added=m + s + 1, collision_checks=50))
            fail = (m, s) == (1, 1)
            rows.append(row("exp2", "patrol-n70", m, "prm", s, wall_time_s=0.05, epochs=2,
                            validated=not fail,
                            leg_success=[True, True, True, not fail],
                            leg_length=[12.0, 12, 12, None if fail else 12],
                            leg_reference_length=[10.0, 10, 10, 10],
                            leg_nodes_added=[0, 0, 0, None if fail else 0],
                            leg_time_s=[0.005] * 4, nodes_added=0, collision_checks=40))
    return pd.DataFrame(rows)


def test_exp2_collapse_and_nodes_by_query(tmp_path):
    res = analyze("exp2", exp2_records(), PROTOCOL, tmp_path)
    t = by_name(res)
    nodes = t["exp2_nodes_added_by_query"].frame.set_index("query")
    assert list(nodes.columns) == ["epoch", "MIRA-PRM", "PRM"]
    assert list(nodes["epoch"]) == [1, 1, 2, 2]
    assert nodes.loc[1, "MIRA-PRM"] == pytest.approx(1.0)            # mean of m + s
    assert nodes.loc[2, "MIRA-PRM"] == pytest.approx(1.0)
    assert nodes.loc[3, "MIRA-PRM"] == pytest.approx(0.0)
    assert nodes.loc[4, "PRM"] == pytest.approx(0.0)                  # the None leg left out
    summ = t["exp2_repeated_queries"].frame.set_index("algorithm")
    assert summ.loc["PRM", "success_pct"] == pytest.approx(75.0)
    assert summ.loc["PRM", "successes"] == 3
    assert summ.loc["MIRA-PRM", "ratio"] == pytest.approx(1.025)      # mean over 4 legs
    assert summ.loc["MIRA-PRM", "time_s"] == pytest.approx(0.105)
    assert summ.loc["MIRA-PRM", "query_time_s"] == pytest.approx(0.04)
    assert summ.loc["PRM", "ratio"] == pytest.approx(1.2)             # complete-seed mission 0
    assert summ.loc["PRM", "ratio_units"] == 1
    assert any(p.name == "nodes_added_by_query.png" for p in res.figures)
    pw = t["exp2_pairwise"].frame
    assert set(pw["baseline"]) == {"PRM"}                             # only what is present
    # 2 missions (1 complete-seed mission for the ratio): fewer than 3 units
    assert list(pw["n"]) == [2, 2, 1]
    assert list(pw["interpretation"]) == ["not testable with 2 missions"] * 2 + [
        "not testable with 1 mission"]


# ------------------------------------------------------------------------------- Exp.5


def exp5_records() -> pd.DataFrame:
    """2 closures x 3 missions x 2 seeds x {local repair, full rebuild}, 8 legs each."""
    rows = []
    for cond in ("gate-lower", "pcs-aisle"):
        for m in range(3):
            for s in range(2):
                for profile, t_ev, nodes, event_len in (("default", 0.01, 25, 11.0),
                                                        ("full-rebuild", 0.05, 420, 10.5)):
                    method = "local-repair" if profile == "default" else profile
                    event = {"name": cond, "leg": 4, "method": method,
                             "event_time_s": t_ev * (1 + 0.1 * m), "nodes_added": nodes}
                    lengths = [10.0] * 8
                    lengths[4] = event_len
                    rows.append(row("exp5", cond, m, "mira-prm", s, profile=profile,
                                    closure=cond, closure_before_leg=4, wall_time_s=0.1,
                                    events=json.dumps([event]), leg_length=lengths,
                                    leg_reference_length=[10.0] * 8))
    return pd.DataFrame(rows)


def test_exp5_reductions(tmp_path):
    res = analyze("exp5", exp5_records(), PROTOCOL, tmp_path)
    t = by_name(res)
    red = t["exp5_reductions"].frame.set_index("condition")
    assert list(red.index) == ["gate-lower", "pcs-aisle"]
    r = red.loc["gate-lower"]
    assert r["time_local"] == pytest.approx(0.011)
    assert r["time_rebuild"] == pytest.approx(0.055)
    assert r["time_change_pct"] == pytest.approx(-80.0)
    assert r["nodes_change_pct"] == pytest.approx(100 * (25 - 420) / 420)
    assert r["event_ratio_penalty"] == pytest.approx(0.05)
    assert r["post_ratio_penalty"] == pytest.approx(0.05 / 4)
    summ = t["exp5_local_repair"].frame.set_index(["condition", "algorithm"])
    assert summ.loc[("gate-lower", "Local repair"), "event_nodes_added"] == pytest.approx(25)
    assert summ.loc[("pcs-aisle", "Full rebuild"), "event_ratio"] == pytest.approx(1.05)
    pw = t["exp5_pairwise"].frame
    assert (pw["n"] == 3).all()                                   # unit = mission x closure
    # 3 missions are enough units, but the exact Wilcoxon over 3 cannot reach 0.05 (2/8)
    assert (pw["interpretation"] == "not testable with 3 missions").all()
    assert any("gate-upper" in n for n in t["exp5_local_repair"].notes)


# ------------------------------------------------------------------------------- Exp.6


def test_exp6_row_order_and_labels(tmp_path):
    rows = []
    for i, (cond, alg, _) in enumerate(reversed(P.EXP6_ROWS)):
        if alg == "loo-inspection":
            continue                                              # one row absent
        for m in range(3):
            rows.append(row("exp6", cond, m, alg, 0, wall_time_s=0.05 + 0.001 * i,
                            ref_ratio=1.04 + 0.01 * i + 0.001 * m, nodes_added=i,
                            collision_checks=1000 + i))
    res = analyze("exp6", pd.DataFrame(rows), PROTOCOL, tmp_path)
    t = by_name(res)
    table = t["exp6_ablation"].frame
    want = [(c, name) for c, a, name in P.EXP6_ROWS if a != "loo-inspection"]
    assert list(zip(table["block"], table["configuration"], strict=True)) == want
    assert list(table["row"]) == [1, 2, 3, 4, 5, 6, 7, 8, 10]
    assert table["algorithm"].iloc[0] == "Uniform-PRM"
    assert any("-inspection" in n and "absent" in n for n in t["exp6_ablation"].notes)
    loo = t["exp6_loo_tests"].frame
    ratio = loo[loo["endpoint"] == D.RATIO_EP.label]
    assert list(ratio["baseline"]) == ["LOO-structure", "LOO-mission flow", "LOO-feedback"]
    assert (ratio["n"] == 3).all()


# ------------------------------------------------------------------------------- Exp.8


def exp8_records() -> pd.DataFrame:
    """eps at 5 levels and B_max at 3 (one via overrides only), 4 missions, 2 seeds."""
    rows = []
    levels = [(f"eps={v}", "{}", v) for v in P.EXP8_LEVELS["eps"]]
    levels += [("b_max=60", "{}", 60), ("b_max=80", "{}", 80),
               ("custom", json.dumps({"b_max_dev": 100}), 100)]
    for cond, over, v in levels:
        for m in range(4):
            for s in range(2):
                rows.append(row("exp8", cond, m, "mira-prm", s, overrides=over,
                                wall_time_s=0.05 + v / 1000 + 0.01 * m,
                                ref_ratio=1.03 + 0.001 * m - v / 10_000,
                                nodes_added=50 + m + (7 if s else 0), collision_checks=100))
    return pd.DataFrame(rows)


def test_exp8_friedman_concordant(tmp_path):
    res = analyze("exp8", exp8_records(), PROTOCOL, tmp_path)
    t = by_name(res)
    fr = t["exp8_friedman"].frame.set_index(["endpoint", "factor"])
    time_eps = fr.loc[(D.TIME_EP.label, "eps")]
    assert time_eps["levels"] == 5 and time_eps["blocks"] == 4
    assert time_eps["kendall_w"] == pytest.approx(1.0)
    ranks = np.tile(np.arange(1, 6), (4, 1))
    assert time_eps["p_value"] == pytest.approx(stats.friedmanchisquare(*ranks.T).pvalue)
    assert fr.loc[(D.TIME_EP.label, "B_max"), "kendall_w"] == pytest.approx(1.0)
    assert fr.loc[(D.RATIO_EP.label, "B_max"), "levels"] == 3
    nodes = fr.loc[(D.NODES_EP.label, "eps")]
    assert nodes["kendall_w"] == pytest.approx(0.0) and nodes["p_value"] == 1.0
    holm = multipletests([fr.loc[(D.TIME_EP.label, f), "p_value"] for f in ("eps", "B_max")],
                         method="holm")[1]
    got = [fr.loc[(D.TIME_EP.label, f), "p_holm"] for f in ("eps", "B_max")]
    assert got == pytest.approx(holm)
    summ = t["exp8_sensitivity"].frame
    assert list(summ["factor"]) == ["eps"] * 5 + ["B_max"] * 3
    assert list(summ["level"])[-3:] == [60, 80, 100]
    assert list(summ["default"]) == [False, False, True, False, False, False, True, False]


def test_exp8_factor_parsing():
    assert from_label("w_m=0.54") == ("w_m", 0.54)
    assert from_label("tau0=0.275") == ("tau0", 0.275)
    assert from_label("b_max=90") == ("B_max", 90.0)
    assert from_label("targets-4") is None
    assert from_overrides('{"priors.weights": [0.24, 0.54, 0.22]}') == ("w_m", 0.54)
    assert from_overrides('{"n0_dev": 100, "priors.eps": 0.05}') == ("eps", 0.05)
    assert from_overrides('{"n0_dev": 100}') is None
