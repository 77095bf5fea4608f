"""The scenario analysis on synthetic records with hand-known answers.

Two maps, buckets 3 and 10, one line per map and bucket (optimum 10 and 40). A* delivers
0.9 x the optimum with its grid path exactly the optimum; PRM delivers 1.1 x on seed 0 and
1.3 x on seed 1 and fails every bucket-10 line on seed 1.
"""

from __future__ import annotations

import pandas as pd
import pytest

from mira.analysis.analyze import analyze
from mira.analysis.scenario_buckets import ORDER, scenario_records
from mira.campaign.spec import Protocol, RunSpec
from mira.errors import InputError
from mira.util.protocol import par2

PROTOCOL = Protocol(deadline_s=60.0, par_factor=2.0, resamples=100)
OPTIMUM = {3: 10.0, 10: 40.0}


def records() -> tuple[pd.DataFrame, list[RunSpec]]:
    rows, specs = [], []
    for alg, seeds in (("astar", [0]), ("prm", [0, 1])):
        for m in ("a", "b"):
            for bucket, opt in OPTIMUM.items():
                for s in seeds:
                    spec = RunSpec("scen", "c", m, f"{m}-l{bucket}", alg, "default", s)
                    ok = not (alg == "prm" and s == 1 and bucket == 10)
                    factor = 0.9 if alg == "astar" else (1.1 if s == 0 else 1.3)
                    wall = 0.5 if alg == "astar" else 2.0
                    rows.append({
                        "run_key": spec.run_key, "experiment": "scen", "condition": "c",
                        "map_id": m, "family": "f", "mission_id": spec.mission_id,
                        "algorithm": alg, "profile": "default", "seed": s, "validated": ok,
                        "path_length": factor * opt if ok else 0.0,
                        "raw_path_length": (opt if alg == "astar" else 1.5 * opt) if ok else None,
                        "wall_time_s": wall if ok else 60.0,
                        "par2_s": par2(wall if ok else 60.0, ok),
                        "scenario_bucket": bucket, "scenario_optimum": opt})
                    specs.append(spec)
    return pd.DataFrame(rows), specs


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    frame, specs = records()
    return analyze("scenarios", frame, PROTOCOL, tmp_path_factory.mktemp("scen"),
                   expected_keys=specs)


def _row(table, algorithm, bucket):
    f = table.frame
    return f[(f["algorithm"] == algorithm) & (f["bucket"] == bucket)].iloc[0]


def test_by_bucket_numbers(result):
    by = result.tables[0]
    assert by.name == "scenarios_by_bucket"
    assert list(by.frame["algorithm"].unique()) == ["A*", "PRM"]
    a = _row(by, "A*", "all")
    assert (a["maps"], a["lines"], a["runs"], a["validated"]) == (2, 4, 4, 4)
    assert a["subopt_mean"] == pytest.approx(0.9) and a["subopt_max"] == pytest.approx(0.9)
    assert a["raw_mean"] == pytest.approx(1.0) and a["time_median_s"] == 0.5
    p3, p10 = _row(by, "PRM", "3"), _row(by, "PRM", "10")
    assert p3["success_pct"] == 100 and p3["subopt_mean"] == pytest.approx(1.2)
    assert p3["subopt_median"] == pytest.approx(1.2) and p3["subopt_max"] == pytest.approx(1.3)
    assert p10["success_pct"] == 50 and p10["subopt_max"] == pytest.approx(1.1)
    assert p10["par2_mean_s"] == pytest.approx((2.0 + 120.0) / 2)
    assert p10["raw_mean"] == pytest.approx(1.5)
    assert [b for b in by.frame["bucket"] if b != "all"][:2] == ["3", "10"]   # numeric order


def test_side_by_side_and_notes(result):
    wide = result.tables[1].frame
    assert list(wide["bucket"]) == ["3", "10", "all"]
    assert list(wide.columns) == ["bucket", "lines", "A* success %", "A* subopt",
                                  "PRM success %", "PRM subopt"]
    last = wide.iloc[-1]
    assert last["PRM success %"] == 75 and last["PRM subopt"] == pytest.approx(
        (1.1 * 4 + 1.3 * 2) / 6)
    notes = " ".join(result.tables[0].notes)
    assert "records used: 12 of 12 expected" in notes
    assert "within 1e-05 (relative" in notes and "on 4 of 4 lines" in notes
    assert (result.out_dir / "tables" / "scenarios_side_by_side.md").is_file()


def test_astar_is_listed_first_and_not_a_scenario_campaign_is_refused():
    assert ORDER[0] == "astar"
    frame, _ = records()
    with pytest.raises(InputError, match="not a scenario campaign"):
        scenario_records(frame.assign(scenario_optimum=None))
    with pytest.raises(InputError, match="lack the columns"):
        scenario_records(frame.drop(columns=["raw_path_length"]))
