"""Exp.9 analysis (`mira analyze`) on a small synthetic holdout whose answers are known by hand.

Layout: 3 families x 2 maps x 2 missions = 12 units, 3 seeds, core ceiling 120, plus a
`resource-72` condition (MIRA only, seed 0). MIRA-PRM validates every run in 1.0 s with paths of
length 10. PRM fails every maze run and seed 0 of rooms_0/m0 (13 failures of 36), otherwise
0.5 s, length 11, and one run over its ceiling. PRM* fails seed 2 of rooms_1/m1, 2.0 s, length
10. LE-HG-PRM (no ceiling) validates everything in 4.0 s, length 12.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from statsmodels.stats.multitest import multipletests

from mira.analysis import stats as S
from mira.analysis import verdict as V
from mira.analysis.analyze import analyze
from mira.analysis.tables import Table, to_latex, to_markdown, to_text
from mira.campaign.spec import Protocol, RunSpec
from mira.errors import InputError
from mira.studies.paper import published as paper

FAMILIES = ("maze", "rooms", "random")
ALGS = ("mira-prm", "prm", "prm-star", "le-hg-prm")
TIME = {"mira-prm": 1.0, "prm": 0.5, "prm-star": 2.0, "le-hg-prm": 4.0}
LENGTH = {"mira-prm": 10.0, "prm": 11.0, "prm-star": 10.0, "le-hg-prm": 12.0}
PROTOCOL = Protocol(deadline_s=60.0, par_factor=2.0, seeds_per_unit=5, resamples=400)
TABLES = ("table3_topology_success", "table4_pairwise_effects", "resource_compliance",
          "clearance", "paper_vs_ours")


def fails(alg: str, fam: str, map_i: int, mission: int, seed: int) -> bool:
    """The hand-chosen failures."""
    if alg == "prm":
        return fam == "maze" or (fam, map_i, mission, seed) == ("rooms", 0, 0, 0)
    return alg == "prm-star" and (fam, map_i, mission, seed) == ("rooms", 1, 1, 2)


def spec(alg: str, fam: str, map_i: int, mission: int, seed: int, condition: str = "core",
         ceiling: int | None = 120) -> RunSpec:
    """The run key of one synthetic run."""
    return RunSpec("exp9", condition, f"{fam}_{map_i}", f"{fam}_{map_i}_m{mission}", alg,
                   "default", seed, None if alg == "le-hg-prm" else ceiling)


def row(run: RunSpec, fam: str, ok: bool, t: float, length: float, resident: int) -> dict:
    """One record with the columns the analysis reads."""
    return {"run_key": run.run_key, "experiment": run.experiment, "condition": run.condition,
            "map_id": run.map_id, "family": fam, "mission_id": run.mission_id,
            "pattern": "random", "algorithm": run.algorithm, "profile": run.profile,
            "seed": run.seed, "node_ceiling": run.node_ceiling,
            "status": "ok" if ok else "failed", "validated": ok, "wall_time_s": t,
            "par2_s": t if ok else 120.0, "path_length": length, "reference_length": 9.0,
            "ref_ratio": length / 9.0, "min_clearance": 1.0, "nodes_resident_max": resident}


def holdout(maps_per_family: int = 2) -> tuple[pd.DataFrame, list[RunSpec]]:
    """The synthetic records and their run specs (core + resource-72)."""
    rows, specs = [], []
    for alg in ALGS:
        for fam in FAMILIES:
            for m in range(maps_per_family):
                for k in range(2):
                    for s in range(3):
                        run = spec(alg, fam, m, k, s)
                        ok = not fails(alg, fam, m, k, s)
                        over = alg == "prm" and (fam, m, k, s) == ("random", 1, 1, 2)
                        resident = 121 if over else (120 if alg != "mira-prm" else 100)
                        rows.append(row(run, fam, ok, TIME[alg] if ok else 60.0, LENGTH[alg],
                                        resident))
                        specs.append(run)
    for fam in FAMILIES:
        for m in range(maps_per_family):
            for k in range(2):
                run = spec("mira-prm", fam, m, k, 0, "resource-72", 72)
                resident = 73 if (fam, m, k) == ("maze", 0, 0) else 72
                rows.append(row(run, fam, True, 1.0, 10.0, resident))
                specs.append(run)
    return pd.DataFrame(rows), specs


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    """One analysis of the full synthetic holdout."""
    df, specs = holdout()
    out = tmp_path_factory.mktemp("exp9")
    return analyze("exp9", df, PROTOCOL, out, seed=7, expected_keys=specs)


@pytest.fixture(scope="module")
def wide(tmp_path_factory):
    """The same design over 3 maps per family (9 maps): enough maps for Holm p < 0.05."""
    df, specs = holdout(maps_per_family=3)
    out = tmp_path_factory.mktemp("exp9-wide")
    return analyze("exp9", df, PROTOCOL, out, seed=7, expected_keys=specs)


def table(result, name: str) -> pd.DataFrame:
    """A result table's frame by name."""
    return {t.name: t for t in result.tables}[name].frame


def effect(result, endpoint: str, baseline: str) -> pd.Series:
    """One Table 4 row."""
    t4 = table(result, "table4_pairwise_effects")
    hit = t4[t4["endpoint"].str.startswith(endpoint) & (t4["baseline"] == baseline)]
    assert len(hit) == 1
    return hit.iloc[0]


# ------------------------------------------------------------------------------- Table 3


def test_table3_counts_per_family_totals_and_robust(result):
    t3 = table(result, "table3_topology_success").set_index("family")
    assert list(t3.columns) == ["MIRA-PRM", "PRM", "PRM*", "LE-HG-PRM"]
    assert t3.loc["Maze", "MIRA-PRM"] == "12/12 (100.00%)"
    assert t3.loc["Maze", "PRM"] == "0/12 (0.00%)"
    assert t3.loc["Rooms", "PRM"] == "11/12 (91.67%)"
    assert t3.loc["Rooms", "PRM*"] == "11/12 (91.67%)"
    assert t3.loc["Random obstacles", "LE-HG-PRM"] == "12/12 (100.00%)"
    # totals over the 3 families; resource-72 records are not counted
    assert t3.loc["Total", "MIRA-PRM"] == "36/36 (100.00%)"
    assert t3.loc["Total", "PRM"] == "23/36 (63.89%)"
    assert t3.loc["Total", "PRM*"] == "35/36 (97.22%)"
    # robust 3/3: PRM loses the 4 maze units and rooms_0/m0; PRM* loses rooms_1/m1
    assert t3.loc["Observed robust 3/3", "PRM"] == "7/12 (58.33%)"
    assert t3.loc["Observed robust 3/3", "PRM*"] == "11/12 (91.67%)"
    assert t3.loc["Observed robust 3/3", "MIRA-PRM"] == "12/12 (100.00%)"


# ------------------------------------------------------------------------------- Table 4


def test_table4_columns_and_order(result):
    t4 = table(result, "table4_pairwise_effects")
    assert list(t4.columns) == ["endpoint", "baseline", "effect", "ci_low", "ci_high", "p_raw",
                                "p_holm", "n_units", "n_maps", "interpretation"]
    assert list(dict.fromkeys(t4["endpoint"])) == [
        "seed-averaged success (pp)", "observed robust 3/3 (pp)", "common-success time (%)",
        "PAR-2 (%)", "path length (%)"]
    assert list(t4["baseline"][:3]) == ["PRM", "PRM*", "LE-HG-PRM"]


def test_success_difference_in_percentage_points(result):
    r = effect(result, "seed-averaged", "PRM")
    assert r["effect"] == pytest.approx(100 * 13 / 36)           # (36 - 23) / 36
    assert effect(result, "seed-averaged", "PRM*")["effect"] == pytest.approx(100 / 36)
    assert effect(result, "seed-averaged", "LE-HG-PRM")["effect"] == pytest.approx(0.0)
    assert r["n_units"] == 12
    assert r["ci_low"] <= r["effect"] <= r["ci_high"]
    # map effects: maze maps 1, 1; rooms_0 (1/3 + 0)/2; the rest 0 -> only the all-same-sign
    # vectors of the 3 non-zero maps reach |T_obs|: p = 2/8
    assert r["p_raw"] == pytest.approx(0.25)
    assert r["n_maps"] == 6
    robust = effect(result, "observed robust", "PRM")
    assert robust["effect"] == pytest.approx(100 * 5 / 12)


def test_par2_relative_effect_is_the_ratio_of_means(result):
    prm = (13 * 120.0 + 23 * 0.5) / 36
    star = (120.0 + 35 * 2.0) / 36
    assert effect(result, "PAR-2", "PRM")["effect"] == pytest.approx(100 * (prm - 1) / prm)
    assert effect(result, "PAR-2", "PRM*")["effect"] == pytest.approx(100 * (star - 1) / star)
    assert effect(result, "PAR-2", "LE-HG-PRM")["effect"] == pytest.approx(75.0)
    assert effect(result, "PAR-2", "PRM")["n_units"] == 12


def test_common_success_time_and_length_use_exact_seed_pairs(result):
    time_prm = effect(result, "common-success time", "PRM")
    assert time_prm["n_units"] == 8                              # no maze unit has a pair
    assert time_prm["effect"] == pytest.approx(-100.0)          # 0.5 s vs MIRA 1.0 s
    assert effect(result, "common-success time", "PRM*")["n_units"] == 12
    le = effect(result, "common-success time", "LE-HG-PRM")
    assert le["effect"] == pytest.approx(75.0)
    assert effect(result, "path length", "PRM")["effect"] == pytest.approx(100 / 11)
    same = effect(result, "path length", "PRM*")
    assert same["effect"] == pytest.approx(0.0)


def test_interpretation_not_testable_with_four_maps(result):
    # 8 units on the 4 non-maze maps and a CI of -100 on both sides: the CI alone would
    # favour PRM, but 4 maps cannot reach p < 0.05 (smallest exact p 2/16)
    r = effect(result, "common-success time", "PRM")
    assert (r["n_units"], r["n_maps"]) == (8, 4)
    assert r["ci_high"] < 0
    assert r["p_raw"] == pytest.approx(2 / 16)
    assert r["interpretation"] == "not testable with 4 maps"


def test_interpretation_favourable_but_not_significant_after_holm(result):
    # 6 maps all favouring MIRA-PRM: raw p = 2/64, but Holm over the 3 baselines of the
    # endpoint (2/64, 2/64 for PRM*, 2/16 for PRM) lifts it to 3 x 2/64 = 0.09375
    le = effect(result, "common-success time", "LE-HG-PRM")
    assert (le["n_units"], le["n_maps"]) == (12, 6)
    assert le["ci_low"] > 0
    assert le["p_raw"] == pytest.approx(2 / 64)
    assert le["p_holm"] == pytest.approx(3 * 2 / 64)
    assert le["interpretation"] == "favourable estimate for MIRA-PRM, not significant"


def test_interpretation_no_clear_difference(result):
    # PRM* paths equal MIRA-PRM's: the effect and its CI are 0 on 6 testable maps
    same = effect(result, "path length", "PRM*")
    assert (same["n_units"], same["n_maps"]) == (12, 6)
    assert same["ci_low"] <= 0 <= same["ci_high"]
    assert same["p_holm"] == pytest.approx(1.0)
    assert same["interpretation"] == "no clear difference"


def test_interpretation_significant_with_nine_maps(wide):
    # 9 maps: PRM's 6 non-maze maps give raw p = 2/64; Holm over 2/512, 2/512 (PRM*, LE-HG-PRM)
    # and 2/64 keeps it at 2/64 < 0.05, and its CI (-100 on both sides) excludes 0
    t = effect(wide, "common-success time", "PRM")
    assert (t["n_units"], t["n_maps"]) == (12, 6)
    assert t["ci_low"] == pytest.approx(-100.0) and t["ci_high"] == pytest.approx(-100.0)
    assert t["p_holm"] == pytest.approx(2 / 64) and t["p_holm"] < 0.05
    assert t["interpretation"] == "favours PRM"
    le = effect(wide, "common-success time", "LE-HG-PRM")
    assert (le["n_units"], le["n_maps"]) == (18, 9)
    assert le["ci_low"] > 0 and le["p_holm"] == pytest.approx(3 * 2 / 512)
    assert le["interpretation"] == "favours MIRA-PRM"
    same = effect(wide, "path length", "PRM*")
    assert same["n_maps"] == 9 and same["ci_low"] <= 0 <= same["ci_high"]
    assert same["interpretation"] == "no clear difference"


def test_interpretation_not_testable_with_one_unit(tmp_path):
    # one mission on one map (PRM validates all its seeds): CI [-100, -100] and p = 1. The CI
    # alone would favour PRM; one unit is not testable
    df, _ = holdout()
    one = df[df["mission_id"] == "rooms_0_m1"]
    res = analyze("exp9", one, PROTOCOL, tmp_path, seed=7)
    r = effect(res, "common-success time", "PRM")
    assert (r["n_units"], r["n_maps"]) == (1, 1)
    assert r["ci_low"] == pytest.approx(-100.0) and r["ci_high"] == pytest.approx(-100.0)
    assert r["p_raw"] == 1.0
    assert r["interpretation"] == "not testable with 1 unit"
    assert set(table(res, "table4_pairwise_effects")["interpretation"]) == {
        "not testable with 1 unit"}


def test_holm_column_matches_statsmodels(result):
    t4 = table(result, "table4_pairwise_effects")
    for _, block in t4.groupby("endpoint", sort=False):
        p = block["p_raw"].to_numpy(float)
        np.testing.assert_allclose(block["p_holm"], multipletests(p, method="holm")[1])


def test_table4_states_the_rule_in_a_note(result):
    notes = {t.name: t for t in result.tables}["table4_pairwise_effects"].notes
    assert V.rule_note("p_holm", V.SIGN_FLIP) in notes
    md = (result.out_dir / "tables" / "table4_pairwise_effects.md").read_text()
    assert V.rule_note("p_holm", V.SIGN_FLIP) in md


# ------------------------------------------------------------------------------- others


def test_resource_table_counts_violations_per_ceiling(result):
    res = table(result, "resource_compliance").set_index(["node_ceiling", "algorithm"])
    assert res.loc[(120, "PRM"), "violations"] == 1
    assert res.loc[(120, "PRM"), "runs"] == 36
    assert res.loc[(120, "PRM"), "validated"] == 23
    assert res.loc[(120, "PRM"), "max_nodes_resident"] == 121
    assert res.loc[(72, "MIRA-PRM"), "violations"] == 1
    assert res.loc[(72, "MIRA-PRM"), "conditions"] == "resource-72"
    assert res.loc[(120, "MIRA-PRM"), "violations"] == 0
    assert "LE-HG-PRM" not in set(res.index.get_level_values("algorithm"))
    notes = {t.name: t for t in result.tables}["resource_compliance"].notes
    assert notes[0] == ("records used: 120 of 120 expected (this table's selection; the "
                        "experiment's other 36 expected records are outside it)")  # LE-HG-PRM's


def test_clearance_table_equal_clearance_is_noninferior(result):
    cl = table(result, "clearance").set_index("baseline")
    assert cl.loc["PRM", "n_units"] == 8
    assert cl.loc["PRM", "median_diff"] == 0.0
    assert (cl["verdict"] == "non-inferior").all()


def test_paper_vs_ours_lists_every_headline_number(result):
    pv = table(result, "paper_vs_ours")
    assert len(pv) == 12 + 4 + 4 + 4 + 2 * 15
    hit = pv[(pv["item"] == "successes (total, of 144)") & (pv["algorithm"] == "PRM")].iloc[0]
    assert (hit["paper"], hit["ours"], hit["difference"]) == (82.0, 23.0, -59.0)


def test_every_file_is_written_and_says_how_many_records(result):
    names = {p.name for p in result.table_files}
    assert names == {f"{t}{ext}" for t in TABLES for ext in (".md", ".csv", ".tex")}
    assert {p.name for p in result.figures} == {"dumbbell.png", "raincloud.png"}
    for path in result.files:
        assert path.exists() and path.stat().st_size > 0
    md = (result.out_dir / "tables" / "table3_topology_success.md").read_text()
    tex = (result.out_dir / "tables" / "table3_topology_success.tex").read_text()
    assert "records used: 144 of 144 expected" in md
    assert "records used: 144 of 144 expected" in tex
    assert result.records_used == 156 and result.records_missing == 0
    assert "table4_pairwise_effects" in result.text()


def test_same_seed_gives_the_same_bytes(tmp_path):
    df, specs = holdout()
    a = analyze("exp9", df, PROTOCOL, tmp_path / "a", seed=3, expected_keys=specs)
    b = analyze("exp9", df, PROTOCOL, tmp_path / "b", seed=3, expected_keys=specs)
    for pa_, pb in zip(a.files, b.files, strict=True):
        assert pa_.read_bytes() == pb.read_bytes(), pa_.name


def test_incomplete_records_need_the_flag_and_are_stated(tmp_path):
    df, specs = holdout()
    short = df.drop(index=[0, 1, 2, 3])                          # 4 MIRA core runs missing
    with pytest.raises(InputError, match="152 of 156 expected"):
        analyze("exp9", short, PROTOCOL, tmp_path / "x", expected_keys=specs)
    res = analyze("exp9", short, PROTOCOL, tmp_path / "y", expected_keys=specs,
                  allow_incomplete=True)
    assert res.records_missing == 4
    note = {t.name: t for t in res.tables}["table3_topology_success"].notes[0]
    assert note.startswith("records used: 140 of 144 expected")
    assert "INCOMPLETE" in note
    # bare run keys: only the experiment-wide count is known
    res = analyze("exp9", short, PROTOCOL, tmp_path / "z", allow_incomplete=True,
                  expected_keys=[s.run_key for s in specs])
    note = {t.name: t for t in res.tables}["table4_pairwise_effects"].notes[0]
    assert note == ("records used: 140 (the experiment has 152 of 156 expected) - INCOMPLETE: "
                    "results cover only these")


def test_unknown_experiment_and_empty_records_are_input_errors(tmp_path):
    df, _ = holdout()
    with pytest.raises(InputError, match="analysis of my-study is not implemented yet"):
        analyze("my-study", df, PROTOCOL, tmp_path)
    with pytest.raises(InputError, match="no records"):
        analyze("exp9", df.iloc[:0], PROTOCOL, tmp_path)
    with pytest.raises(InputError, match="condition 'core'"):
        analyze("smoke", df[df["condition"] != "core"], PROTOCOL, tmp_path)


def test_resamples_default_from_protocol_and_override(tmp_path):
    df, _ = holdout()
    res = analyze("smoke", df, PROTOCOL, tmp_path / "p")
    assert "400 resamples" in " ".join({t.name: t for t in res.tables}[
        "table4_pairwise_effects"].notes)
    res = analyze("smoke", df, PROTOCOL, tmp_path / "o", resamples=50)
    assert "50 resamples" in " ".join({t.name: t for t in res.tables}[
        "table4_pairwise_effects"].notes)


# ------------------------------------------------------------------------------- renderers


def test_renderers_escape_and_format():
    frame = pd.DataFrame({"name": ["a_b", "c|d"], "x": [1.23456, np.nan], "n": [1, 2]})
    t = Table("demo", "Demo 100%", frame, ("records used: 2",), {"x": ".2f"})
    md = to_markdown(t)
    assert "| a_b | 1.23 | 1 |" in md and "c\\|d" in md and "n/a" in md
    tex = to_latex(t)
    assert r"a\_b" in tex and r"Demo 100\%" in tex and "records used: 2" in tex
    assert "demo: Demo 100%" in to_text(t)


def test_paper_numbers_pass_the_spec_consistency_checks():
    total = paper.EXP9_SUCCESS_TOTAL
    for alg, n in total.items():
        assert sum(paper.EXP9_SUCCESS_BY_FAMILY[f][alg] for f in FAMILIES) == n
    t4 = paper.EXP9_TABLE4
    for base in paper.EXP9_BASELINES:
        diff = 100 * (total[S.MIRA] - total[base]) / 144
        assert t4[(paper.ENDPOINT_SUCCESS, base)].effect == pytest.approx(diff, abs=0.01)
        rob = 100 * (paper.EXP9_ROBUST[S.MIRA] - paper.EXP9_ROBUST[base]) / 48
        assert t4[(paper.ENDPOINT_ROBUST, base)].effect == pytest.approx(rob, abs=0.01)
        par2 = S.relative_effect([paper.EXP9_MEAN_PAR2[base]], [paper.EXP9_MEAN_PAR2[S.MIRA]])
        assert t4[(paper.ENDPOINT_PAR2, base)].effect == pytest.approx(par2, abs=0.01)
