"""Exp.7 analysis (Table S1) on synthetic records whose answers are known by hand.

Layout: 3 maps (one per family) x 2 missions = 6 units, 2 seeds. MIRA-PRM validates every run
(0.06 s, ratio 1.01). PRM fails seed 1 of unit regular/m0 (the seed that succeeds there has
ratio 2.0, which must not enter the complete-seed ratio), otherwise 0.03 s, ratio 1.05. IAPF
fails both seeds of half the units (failures take 60 s, not counted in the time), otherwise
8.0 s, ratio 1.02.
"""

from __future__ import annotations

import pandas as pd
import pytest

from mira.analysis.analyze import analyze
from mira.campaign.spec import Protocol

FAMILIES = ("regular", "cross-zone", "bottleneck")
PROTOCOL = Protocol(deadline_s=60.0, par_factor=2.0, resamples=100)
IAPF_FAILS = {("regular", 0), ("regular", 1), ("bottleneck", 0)}


def outcome(alg: str, fam: str, mission: int, seed: int) -> tuple[bool, float, float]:
    """(validated, wall time, reference ratio) of one run."""
    if alg == "mira-prm":
        return True, 0.06, 1.01
    if alg == "prm":
        if (fam, mission) == ("regular", 0):
            return (True, 0.03, 2.0) if seed == 0 else (False, 0.5, float("nan"))
        return True, 0.03, 1.05
    if (fam, mission) in IAPF_FAILS:
        return False, 60.0, float("nan")
    return True, 8.0, 1.02


def records() -> pd.DataFrame:
    """The synthetic Exp.7 records."""
    rows = []
    for alg in ("mira-prm", "prm", "iapf"):
        for fam in FAMILIES:
            for m in range(2):
                for s in range(2):
                    ok, t, ratio = outcome(alg, fam, m, s)
                    rows.append({"run_key": f"{alg}-{fam}-{m}-{s}", "experiment": "exp7",
                                 "condition": "cross-family", "family": fam,
                                 "map_id": f"{fam}-s0", "mission_id": f"{fam}-m{m}",
                                 "algorithm": alg, "profile": "default", "seed": s,
                                 "validated": ok, "wall_time_s": t, "ref_ratio": ratio})
    return pd.DataFrame(rows)


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    """One Exp.7 analysis of the synthetic records."""
    df = records()
    return analyze("exp7", df, PROTOCOL, tmp_path_factory.mktemp("exp7"),
                   expected_keys=list(df["run_key"]))


def s1(result) -> pd.DataFrame:
    """Table S1 indexed by display name."""
    return {t.name: t for t in result.tables}["tableS1_cross_family"].frame.set_index("algorithm")


def test_table_s1_numbers(result):
    t = s1(result)
    assert list(t.index) == ["MIRA-PRM", "PRM", "IAPF"]             # the paper's row order
    assert t.loc["MIRA-PRM", "success_pct"] == pytest.approx(100.0)
    assert t.loc["MIRA-PRM", "time_s"] == pytest.approx(0.06)
    assert t.loc["PRM", "success_pct"] == pytest.approx(100 * 11 / 12)
    assert t.loc["PRM", "robust_pct"] == pytest.approx(100 * 5 / 6)
    assert t.loc["PRM", "ratio"] == pytest.approx(1.05)             # the 2.0 seed is excluded
    assert t.loc["PRM", "ratio_units"] == 5
    assert t.loc["IAPF", "success_pct"] == pytest.approx(50.0)
    assert t.loc["IAPF", "robust_pct"] == pytest.approx(50.0)
    assert t.loc["IAPF", "time_s"] == pytest.approx(8.0)            # failed runs not counted
    assert t.loc["IAPF", "ratio"] == pytest.approx(1.02)
    assert (t.loc["IAPF", "ratio_units"], t.loc["IAPF", "units"]) == (3, 6)
    assert t.loc["IAPF", "runs"] == 12


def test_unit_count_note_for_partial_path_summaries(result):
    notes = {t.name: t for t in result.tables}["tableS1_cross_family"].notes
    assert notes[0] == "records used: 36 of 36 expected"
    assert "IAPF: path-quality summary available for 3/6 units" in notes
    assert "PRM: path-quality summary available for 5/6 units" in notes
    md = (result.out_dir / "tables" / "tableS1_cross_family.md").read_text()
    assert "IAPF: path-quality summary available for 3/6 units" in md


def test_paper_comparison_and_files(result):
    pv = {t.name: t for t in result.tables}["paper_vs_ours"].frame
    hit = pv[(pv["algorithm"] == "IAPF") & (pv["item"] == "ratio units")].iloc[0]
    assert (hit["paper"], hit["ours"], hit["difference"]) == (32.0, 3.0, -29.0)
    assert len(pv) == 11 * 5
    assert pv[pv["algorithm"] == "RRT*"]["ours"].isna().all()       # not in these records
    names = {p.name for p in result.files}
    for stem in ("tableS1_cross_family", "paper_vs_ours"):
        assert {f"{stem}.md", f"{stem}.csv", f"{stem}.tex"} <= names
    assert "time_vs_ratio.png" in names
    assert all(p.stat().st_size > 0 for p in result.files)


def test_incomplete_exp7_states_used_vs_expected(tmp_path):
    df = records()
    keys = list(df["run_key"])
    res = analyze("exp7", df.iloc[2:], PROTOCOL, tmp_path, expected_keys=keys,
                  allow_incomplete=True)
    note = {t.name: t for t in res.tables}["tableS1_cross_family"].notes[0]
    assert note.startswith("records used: 34 of 36 expected")


def test_exp7_is_deterministic(tmp_path):
    df = records()
    a = analyze("exp7", df, PROTOCOL, tmp_path / "a")
    b = analyze("exp7", df, PROTOCOL, tmp_path / "b")
    for pa_, pb in zip(a.files, b.files, strict=True):
        assert pa_.read_bytes() == pb.read_bytes(), pa_.name
