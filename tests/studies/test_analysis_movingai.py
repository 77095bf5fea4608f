"""The movingai study's analysis on synthetic records with hand-known answers, and end to end.

Layout: 2 families x 2 maps x 2 missions = 8 units, 5 seeds, ceilings 120 and 400, plus an A*
reference condition. MIRA-PRM (default) fails every maze run at 120 and none at 400; its
`anytime` profile never fails; PRM fails seeds 0-1 of every unit at both ceilings; PRM* fails
seed 0 of the maze units at 120 only; LE-HG-PRM never fails.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from _cli import run

from mira.analysis import verdict as V
from mira.analysis.analyze import analyze, method_labels
from mira.campaign.spec import Protocol, RunSpec
from mira.util.protocol import par2

REPO = Path(__file__).resolve().parents[2]
FAMILIES = ("maze", "room")
METHODS = (("mira-prm", "default"), ("mira-prm", "anytime"), ("prm", "default"),
           ("prm-star", "default"), ("le-hg-prm", "default"))
PROTOCOL = Protocol(deadline_s=60.0, par_factor=2.0, resamples=300)


def fails(alg: str, profile: str, fam: str, seed: int, ceiling: int) -> bool:
    """The hand-chosen failures."""
    if alg == "mira-prm":
        return profile == "default" and fam == "maze" and ceiling == 120
    if alg == "prm":
        return seed < 2
    return alg == "prm-star" and fam == "maze" and seed == 0 and ceiling == 120


def records(maps: int = 2) -> tuple[pd.DataFrame, list[RunSpec]]:
    """The synthetic records and their run specs."""
    rows, specs = [], []
    conditions = [("ceiling-120", 120, METHODS), ("ceiling-400", 400, METHODS),
                  ("reference", None, (("astar", "default"),))]
    for cond, ceiling, methods in conditions:
        for alg, profile in methods:
            for fam in FAMILIES:
                for m in range(maps):
                    for k in range(2):
                        for s in range(5):
                            bound = None if alg in ("le-hg-prm", "astar") else ceiling
                            spec = RunSpec("movingai", cond, f"{fam}_{m}", f"{fam}_{m}_m{k}",
                                           alg, profile, s, bound)
                            ok = not fails(alg, profile, fam, s, ceiling or 0)
                            t = 1.0 if alg == "mira-prm" else 2.0
                            rows.append({
                                "run_key": spec.run_key, "experiment": "movingai",
                                "condition": cond, "map_id": spec.map_id, "family": fam,
                                "mission_id": spec.mission_id, "algorithm": alg,
                                "profile": profile, "seed": s, "node_ceiling": bound,
                                "validated": ok, "wall_time_s": t if ok else 60.0,
                                "par2_s": par2(t if ok else 60.0, ok),
                                "path_length": 10.0, "status": "ok" if ok else "failed"})
                            specs.append(spec)
    return pd.DataFrame(rows), specs


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    df, specs = records()
    return analyze("movingai", df, PROTOCOL, tmp_path_factory.mktemp("mai"), seed=3,
                   expected_keys=specs)


def table(result, name: str) -> pd.DataFrame:
    return {t.name: t for t in result.tables}[name].frame


def test_profiles_become_methods_only_beside_each_other():
    df, _ = records()
    labelled = method_labels(df)
    assert set(labelled["algorithm"]) == {"mira-prm", "mira-prm:anytime", "prm", "prm-star",
                                          "le-hg-prm", "astar"}
    one = df[df["profile"] == "default"].assign(profile="frozen")
    assert set(method_labels(one)["algorithm"]) == set(one["algorithm"])


def test_success_by_family_and_ceiling(result):
    s = table(result, "movingai_success").set_index(["condition", "family", "algorithm"])
    assert s.loc[("ceiling-120", "maze", "mira-prm"), "successes"] == 0
    assert s.loc[("ceiling-120", "room", "mira-prm"), "successes"] == 20
    assert s.loc[("ceiling-120", "all", "mira-prm"), "success_pct"] == 50.0
    assert s.loc[("ceiling-400", "all", "mira-prm"), "success_pct"] == 100.0
    assert s.loc[("ceiling-120", "all", "mira-prm:anytime"), "robust"] == 8
    prm = s.loc[("ceiling-120", "all", "prm")]
    assert (prm["runs"], prm["successes"], prm["robust"], prm["seeds"]) == (40, 24, 0, 5)
    star = s.loc[("ceiling-120", "maze", "prm-star")]
    assert (star["successes"], star["robust"]) == (16, 0)
    assert s.loc[("reference", "all", "astar"), "success_pct"] == 100.0
    assert pd.isna(s.loc[("reference", "all", "astar"), "ceiling"])


def test_effects_per_profile_baseline_and_ceiling(result):
    e = table(result, "movingai_effects")
    assert set(e["ceiling"]) == {120, 400}
    assert set(e["mira"]) == {"MIRA-PRM", "MIRA-PRM (anytime)"}
    assert len(e) == 2 * 2 * 3 * 5  # ceilings x profiles x baselines x endpoints
    pick = e.set_index(["ceiling", "mira", "endpoint", "baseline"])["effect"]
    # seed-averaged success in pp: anytime 100% against PRM's 60%; default at 120: 50% - 60%
    assert pick[(120, "MIRA-PRM (anytime)", "seed-averaged success (pp)", "PRM")] == \
        pytest.approx(40.0)
    assert pick[(120, "MIRA-PRM", "seed-averaged success (pp)", "PRM")] == pytest.approx(-10.0)
    # PRM* fails 1 of 5 seeds on the 4 maze units at 120: 90% overall
    assert pick[(120, "MIRA-PRM (anytime)", "seed-averaged success (pp)", "PRM*")] == \
        pytest.approx(10.0)
    # common-success time: MIRA 1.0 s against 2.0 s is +50%
    assert pick[(400, "MIRA-PRM", "common-success time (%)", "LE-HG-PRM")] == \
        pytest.approx(50.0)
    assert np.isfinite(e["p_holm"].dropna()).all() and (e["p_holm"].dropna() <= 1).all()


def test_effects_over_four_maps_are_not_testable(result):
    # 4 maps: the exact sign-flip's smallest p is 2/16, so no row can be significant, even
    # where the CI excludes 0 (the CI-only reading said "favours ...")
    e = table(result, "movingai_effects")
    assert e["n_maps"].max() == 4
    want = [f"not testable with {n} map{'s' * (n != 1)}" if u >= 3 else
            f"not testable with {u} unit{'s' * (u != 1)}"
            for u, n in zip(e["n_units"], e["n_maps"], strict=True)]
    assert list(e["interpretation"]) == want
    key = e.set_index(["ceiling", "mira", "endpoint", "baseline"])
    r = key.loc[(120, "MIRA-PRM (anytime)", "seed-averaged success (pp)", "PRM")]
    assert (r["n_units"], r["n_maps"]) == (8, 4)
    assert r["ci_low"] > 0 and r["p_raw"] == pytest.approx(2 / 16)
    assert r["interpretation"] == "not testable with 4 maps"
    notes = {t.name: t for t in result.tables}["movingai_effects"].notes
    assert V.rule_note("p_holm", V.SIGN_FLIP) in notes


def test_effects_name_the_profile_in_the_interpretation(tmp_path):
    # 2 families x 4 maps x 2 missions: 8 maps, so rows can be significant; the anytime
    # profile never fails and PRM fails seeds 0-1, so success favours "MIRA-PRM (anytime)"
    df, _ = records(maps=4)
    res = analyze("movingai", df, PROTOCOL, tmp_path, seed=3)
    e = table(res, "movingai_effects").set_index(["ceiling", "mira", "endpoint", "baseline"])
    r = e.loc[(120, "MIRA-PRM (anytime)", "seed-averaged success (pp)", "PRM")]
    assert (r["n_units"], r["n_maps"]) == (16, 8)
    assert r["ci_low"] == pytest.approx(40.0) and r["p_holm"] < 0.05
    assert r["interpretation"] == "favours MIRA-PRM (anytime)"
    # the default profile fails every maze run at 120 (maze maps -60 pp, room maps +40 pp):
    # within-family resamples all give -10 pp, so the CI excludes 0, but the map-level signs
    # disagree and the sign-flip p is far from 0.05
    d = e.loc[(120, "MIRA-PRM", "seed-averaged success (pp)", "PRM")]
    assert d["n_maps"] == 8 and d["ci_high"] == pytest.approx(-10.0)
    assert d["p_holm"] > 0.5
    assert d["interpretation"] == "favourable estimate for PRM, not significant"
    # anytime and LE-HG-PRM both validate every run: 0 pp on 8 maps
    z = e.loc[(120, "MIRA-PRM (anytime)", "seed-averaged success (pp)", "LE-HG-PRM")]
    assert z["n_maps"] == 8 and z["ci_low"] <= 0 <= z["ci_high"]
    assert z["interpretation"] == "no clear difference"


def test_figure_and_files(result):
    assert [p.name for p in result.figures] == ["success_vs_ceiling.png"]
    assert all(p.exists() and p.stat().st_size > 0 for p in result.files)
    assert result.records_missing == 0


def test_smoke_study_runs_and_analyses_end_to_end(capsys, tmp_path):
    opts = ["--experiments-dir", REPO / "experiments", "--manifests-dir", REPO / "manifests",
            "--results-dir", tmp_path / "r"]
    code, out, _ = run(["run", "smoke-movingai", "--no-memory", *opts], capsys)
    assert code == 0 and "156 runs done" in out
    code, out, _ = run(["validate", "smoke-movingai", *opts], capsys)
    assert code == 0 and "clean" in out
    code, out, _ = run(["analyze", "smoke-movingai", *opts], capsys)
    assert code == 0 and "movingai_effects" in out and "MIRA-PRM (anytime)" in out
    assert (tmp_path / "r" / "smoke-movingai" / "figures" / "success_vs_ceiling.png").exists()
