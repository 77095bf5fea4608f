"""Campaigns whose missions come from Moving AI scenario files: definition parsing, run keys,
freezing, running, records, validation, and the CLI's one-line errors (exit 2)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pandas as pd
import pytest
import yaml
from _cli import run

from mira.campaign.definition import load_definition
from mira.campaign.expand import load_design
from mira.campaign.manifest import deep_problems, load_manifest
from mira.campaign.spec import SCENARIO_PATTERN
from mira.errors import InputError
from mira.grid.scenarios import read_scenario
from mira.records.parts import read_frame

REPO = Path(__file__).resolve().parents[2]
ROOM = REPO / "data" / "maps" / "movingai" / "room"


def _definition(tmp_path: Path, **missions) -> dict:
    return {
        "title": "tiny scenario campaign", "factor": "algorithm",
        "analysis": "scenarios",
        "protocol": {"deadline_s": 60, "par_factor": 2},
        "maps": {"files": [{"path": "../maps/room-32-32-4.map", "family": "room"}]},
        "missions": {"scenarios": ["../maps/room-32-32-4-even-1.scen"], "buckets": [2, 5],
                     "per_bucket": 2, **missions},
        "seeds": 2,
        "conditions": [{"label": "ceiling-200", "node_ceiling": 200, "algorithms": ["prm"]},
                       {"label": "reference", "seeds": [0], "algorithms": ["astar"]}],
    }


@pytest.fixture
def study(tmp_path):
    (tmp_path / "maps").mkdir()
    (tmp_path / "experiments").mkdir()
    for name in ("room-32-32-4.map", "room-32-32-4-even-1.scen"):
        shutil.copyfile(ROOM / name, tmp_path / "maps" / name)
    return tmp_path


def _write(study: Path, doc: dict, name: str = "scen.yaml") -> Path:
    path = study / "experiments" / name
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def _fails(path: Path, *fragments: str) -> str:
    with pytest.raises(InputError) as info:
        load_design(str(path))
    msg = str(info.value)
    assert msg.startswith(str(path)) and "\n" not in msg, msg
    for fragment in fragments:
        assert fragment in msg, msg
    return msg


def test_lines_become_one_target_missions_with_bucket_and_optimum(study):
    path = _write(study, _definition(study))
    design = load_design(str(path))
    scen = read_scenario(study / "maps" / "room-32-32-4-even-1.scen")
    want = [s for b in (2, 5) for s in [x for x in scen.lines if x.bucket == b][:2]]
    assert [m.mission_id for m in design.missions] == [
        f"room-32-32-4-even-1-l{s.line}" for s in want]
    m = design.missions[0]
    assert m.pattern == SCENARIO_PATTERN and m.n_targets == 1
    assert m.poses == (want[0].start, want[0].goal) and m.bucket == 2
    assert m.optimum == want[0].optimum
    assert m.source == f"../maps/room-32-32-4-even-1.scen:{want[0].line}"
    # 4 missions x (prm x 2 seeds + astar x 1)
    assert len(design.runs) == 12 and design.expected_records == 12
    assert [r.run_key for r in load_design(str(path)).runs] == [r.run_key for r in design.runs]
    assert [(r.condition, r.mission_id, r.seed) for r in design.runs[:3]] == [
        ("ceiling-200", design.missions[0].mission_id, 0),
        ("ceiling-200", design.missions[0].mission_id, 1),
        ("ceiling-200", design.missions[1].mission_id, 0)]


def test_per_file_buckets_and_explicit_map(study):
    doc = _definition(study, scenarios=[{"path": "../maps/room-32-32-4-even-1.scen",
                                         "map": "room-32-32-4", "buckets": [7]}])
    defn = load_definition(str(_write(study, doc)))
    assert [s.bucket for s in defn.missions.sources[0].lines] == [7, 7]
    doc = _definition(study)
    doc["missions"].pop("buckets")
    doc["missions"].pop("per_bucket")
    every = read_scenario(study / "maps" / "room-32-32-4-even-1.scen").lines
    assert len(load_design(str(_write(study, doc))).missions) == len(every)


@pytest.mark.parametrize("missions, fragments", [
    ({"buckets": [99]}, ("missions.scenarios[0]", "bucket 99: no line has it")),
    ({"per_bucket": 11}, ("missions.scenarios[0]", "per_bucket asks for 11")),
    ({"per_bucket": 0}, ("missions.per_bucket", "must be an integer in [1, ")),
    ({"buckets": [-1]}, ("missions.buckets[0]", "must be an integer in [0, ")),
    ({"seed_base": 3}, ("missions.seed_base", "unknown key")),
    ({"scenarios": ["../maps/missing.scen"]}, ("missions.scenarios[0].path", "does not exist")),
    ({"scenarios": [{"path": "../maps/room-32-32-4-even-1.scen", "map": "nope"}]},
     ("missions.scenarios[0].map", "unknown map id 'nope'")),
])
def test_definition_errors_name_file_and_field(study, missions, fragments):
    _fails(_write(study, _definition(study, **missions)), *fragments)


def test_a_scenario_of_another_map_and_a_map_without_scenario(study):
    shutil.copyfile(REPO / "data/maps/movingai/maze/maze-32-32-2.map",
                    study / "maps" / "maze-32-32-2.map")
    doc = _definition(study, scenarios=[{"path": "../maps/room-32-32-4-even-1.scen",
                                         "map": "maze-32-32-2"}])
    doc["maps"]["files"].append("../maps/maze-32-32-2.map")
    _fails(_write(study, doc), "room-32-32-4-even-1.scen: line 2: field 'map': names "
           "'room-32-32-4.map', but the scenario is paired with 'maze-32-32-2.map'")
    doc = _definition(study)
    doc["maps"]["files"].append("../maps/maze-32-32-2.map")
    _fails(_write(study, doc), "maps: map 'maze-32-32-2' has no scenario file")


def _bad_scen(study: Path, line_no: int, field: int, value: str) -> None:
    path = study / "maps" / "room-32-32-4-even-1.scen"
    rows = path.read_text().splitlines()
    cells = rows[line_no - 1].split("\t")
    cells[field] = value
    rows[line_no - 1] = "\t".join(cells)
    path.write_text("\n".join(rows) + "\n")


@pytest.mark.parametrize("field, value, fragment", [
    (4, "32", "line 5: field 'start x': 32 is out of bounds (allowed 0..31 on the 32x32 map)"),
    (1, "maps/other.map", "line 5: field 'map': names 'maps/other.map'"),
    (7, "x", "line 5: field 'goal y': must be an integer >= 0, got 'x'"),
    (8, "", "line 5: field 'optimal length': must be a finite number >= 0"),
])
def test_cli_freeze_reports_a_bad_line_in_one_line_exit_2(study, capsys, field, value,
                                                          fragment):
    path = _write(study, _definition(study))
    _bad_scen(study, 5, field, value)
    code, out, err = run(["freeze", path, "--manifests-dir", study / "manifests"], capsys)
    assert code == 2 and fragment in err and "room-32-32-4-even-1.scen" in err
    assert len(err.strip().splitlines()) == 1, err
    assert not (study / "manifests").exists() or not any((study / "manifests").rglob("*.yaml"))


def test_cli_obstacle_start_exit_2(study, capsys):
    path = _write(study, _definition(study))
    _bad_scen(study, 5, 4, "0")          # column 0 of room-32-32-4 is its outer wall
    _bad_scen(study, 5, 5, "0")
    code, _, err = run(["freeze", path, "--manifests-dir", study / "manifests"], capsys)
    assert code == 2 and "line 5: fields 'start x', 'start y': cell (0, 0) is an obstacle" in err


def test_freeze_run_validate_analyze_records_carry_bucket_and_optimum(study, capsys):
    path = _write(study, _definition(study))
    opts = ["--manifests-dir", study / "manifests", "--results-dir", study / "results"]
    code, out, err = run(["run", path, "--jobs", "1", "--no-memory", *opts], capsys)
    assert code == 0, err
    code, out, err = run(["validate", path, "--deep", *opts], capsys)
    assert code == 0 and "clean" in out, out + err
    manifest = load_manifest(study / "manifests" / "scen")
    mission = next(iter(manifest.missions.values()))
    assert mission.bucket == 2 and mission.source.endswith(".scen:" + mission.mission_id
                                                           .rsplit("-l", 1)[1])
    assert deep_problems(manifest, path.parent) == []
    recs = read_frame(study / "results" / "scen" / "records")
    assert len(recs) == 12 and set(recs["scenario_bucket"]) == {2, 5}
    astar = recs[recs["algorithm"] == "astar"]
    assert ((astar["raw_path_length"] - astar["scenario_optimum"]).abs()
            <= 1e-6 * astar["scenario_optimum"]).all()
    assert (astar["path_length"] <= astar["raw_path_length"] + 1e-9).all()
    code, out, err = run(["analyze", path, *opts], capsys)
    assert code == 0, err
    table = pd.read_csv(study / "results" / "scen" / "tables" / "scenarios_by_bucket.csv")
    a_all = table[(table["algorithm"] == "A*") & (table["bucket"] == "all")].iloc[0]
    assert a_all["lines"] == 4 and a_all["success_pct"] == 100
    assert a_all["raw_mean"] == pytest.approx(1.0, abs=1e-6)
    assert "on 4 of 4 lines" in out


def test_shipped_movingai_scen_design_and_its_committed_manifest(capsys):
    design = load_design("movingai-scen", REPO / "experiments")
    assert (len(design.maps), len(design.missions), len(design.runs)) == (20, 182, 3640)
    assert {m.pattern for m in design.missions} == {SCENARIO_PATTERN}
    assert {r.algorithm for r in design.runs if r.condition == "reference"} == {"astar"}
    code, out, _ = run(["validate", "movingai-scen", "--experiments-dir", REPO / "experiments",
                        "--manifests-dir", REPO / "manifests", "--results-dir",
                        REPO / "no-such-results"], capsys)
    assert code == 0, out
