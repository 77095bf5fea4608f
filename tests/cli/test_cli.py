"""The `mira` commands as a user runs them: outputs, exit codes, and bad input."""

import json

import numpy as np
import pytest
from _cli import run
from _paths import MOVINGAI_DIR as MOVINGAI

from mira.grid.map_files import load_grid


@pytest.fixture
def rooms_map(tmp_path, capsys):
    path = tmp_path / "rooms.npy"
    code, out, _ = run(["maps", "generate", "rooms", "--seed", "3", "--out", path], capsys)
    assert code == 0 and "wrote" in out
    return path


def test_generate_info_and_show(tmp_path, capsys, rooms_map):
    code, out, _ = run(["maps", "info", rooms_map, "--json"], capsys)
    info = json.loads(out)
    assert code == 0
    assert (info["height"], info["width"]) == (96, 128)
    assert info["components"] == 1
    assert 0.5 < info["free_fraction"] < 0.95
    png = tmp_path / "rooms.png"
    code, _, _ = run(["maps", "show", rooms_map, "--poses", "5,5;50,60", "--out", png], capsys)
    assert code == 0 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_generate_writes_map_format_and_closures_sidecar(tmp_path, capsys):
    out = tmp_path / "gc.map"
    code, text, _ = run(["maps", "generate", "gate-closure", "--out", out], capsys)
    assert code == 0
    assert out.read_text().startswith("type octile\nheight 96\nwidth 128\nmap\n")
    closures = json.loads((tmp_path / "gc.closures.json").read_text())
    assert set(closures) == {"gate-lower", "gate-upper", "pcs-aisle"}
    assert "gc.closures.json" in text


def test_param_override_changes_the_map(tmp_path, capsys):
    a, b = tmp_path / "a.npy", tmp_path / "b.npy"
    run(["maps", "generate", "maze", "--out", a], capsys)
    code, _, _ = run(["maps", "generate", "maze", "--param", "corridor_width=4", "--out", b],
                     capsys)
    assert code == 0
    assert load_grid(a).free_count > load_grid(b).free_count


def test_mission_plan_verify_round_trip(tmp_path, capsys, rooms_map):
    code, poses, _ = run(["missions", "generate", rooms_map, "--pattern", "distributed",
                          "--targets", "5", "--seed", "1"], capsys)
    assert code == 0 and poses.count(";") == 5
    paths = tmp_path / "paths.json"
    code, out, _ = run(["plan", rooms_map, "--poses", poses.strip(), "--algorithm", "astar",
                        "--json", "--out", paths, "--plot", tmp_path / "p.png"], capsys)
    doc = json.loads(out)
    assert code == 0
    assert doc["algorithm"] == "astar" and doc["success"] and doc["validated"]
    assert doc["ref_ratio"] == 1.0
    assert len(doc["legs"]) == 5 and len(doc["leg_results"]) == 5
    for leg in doc["leg_results"]:
        assert leg["success"]
        assert leg["reference_grid_length"] >= leg["reference_length"] - 1e-9
    for key in ("collision_cells", "out_of_bounds_cells", "invalid_segments",
                "goal_mismatches", "min_clearance", "wall_time_s", "reference_length"):
        assert key in doc
    assert doc["collision_cells"] == doc["invalid_segments"] == doc["goal_mismatches"] == 0
    code, out, _ = run(["verify", rooms_map, paths, "--json"], capsys)
    assert code == 0 and json.loads(out)["valid"]
    assert (tmp_path / "p.png").exists()


def test_verify_reports_an_invalid_path_with_exit_1(tmp_path, capsys):
    grid = np.ones((10, 10), dtype=bool)
    grid[3:7, 5] = False
    map_path = tmp_path / "wall.npy"
    np.save(map_path, grid)
    paths = tmp_path / "bad.json"
    paths.write_text(json.dumps({"poses": [[5, 2], [5, 8]], "legs": [[[5, 2], [5, 8]]]}))
    code, out, _ = run(["verify", map_path, paths, "--json"], capsys)
    rep = json.loads(out)
    assert code == 1
    assert not rep["valid"] and rep["collision_cells"] == 1 and rep["invalid_segments"] == 1
    paths.write_text(json.dumps({"poses": [[5, 2], [5, 8]], "legs": [[[5, 2], [5, 12]]]}))
    code, out, _ = run(["verify", map_path, paths, "--json"], capsys)
    rep = json.loads(out)
    assert code == 1 and rep["out_of_bounds_cells"] > 0 and rep["goal_mismatches"] == 1


def test_plan_on_a_moving_ai_map(capsys):
    map_path = MOVINGAI / "room" / "room-32-32-4.map"
    code, out, _ = run(["plan", map_path, "--poses", "1,1;30,30;1,30", "--json"], capsys)
    doc = json.loads(out)
    assert code == 0 and doc["validated"] and doc["legs_completed"] == 2


def test_algorithms_lists_astar(capsys):
    code, out, _ = run(["algorithms"], capsys)
    assert code == 0 and out.startswith("astar")


@pytest.mark.parametrize(
    ("argv_tail", "needle"),
    [
        (["--poses", "1,1;x,3"], "--poses"),
        (["--poses", "0,5;1,1"], "obstacle"),
        (["--poses", "1,1;99,99"], "outside"),
        (["--poses", "1,1;1,8"], "reachable"),
        (["--poses", "1,1;2,2", "--algorithm", "nope"], "unknown algorithm 'nope'"),
        (["--poses", "1,1;2,2", "--out", "paths.txt"], "--out"),
    ],
)
def test_plan_bad_input_exits_2_with_one_message(tmp_path, capsys, monkeypatch, argv_tail,
                                                  needle):
    monkeypatch.chdir(tmp_path)
    free = np.ones((10, 10), dtype=bool)
    free[:, 5] = False  # two halves
    np.save(tmp_path / "halves.npy", free)
    code, out, err = run(["plan", "halves.npy", *argv_tail], capsys)
    assert code == 2
    assert needle in err and err.startswith("mira: error:")
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["halves.npy"]


def test_missing_or_malformed_map_file_exits_2(tmp_path, capsys):
    code, _, err = run(["maps", "info", tmp_path / "nope.map"], capsys)
    assert code == 2 and "nope.map" in err
    bad = tmp_path / "bad.map"
    bad.write_text("type octile\nheight 2\nwidth 3\nmap\n...\n..\n")
    out_png = tmp_path / "x.png"
    code, _, err = run(["maps", "show", bad, "--out", out_png], capsys)
    assert code == 2 and "bad.map" in err and "line" in err
    assert not out_png.exists()


def test_malformed_paths_file_exits_2(tmp_path, capsys, rooms_map):
    paths = tmp_path / "p.json"
    paths.write_text('{"poses": [[1, 1]], "legs": ')
    code, _, err = run(["verify", rooms_map, paths], capsys)
    assert code == 2 and "p.json" in err
    paths.write_text(json.dumps({"poses": [[1, 1], [2, 2]], "legs": [[[1, "a"]]]}))
    code, _, err = run(["verify", rooms_map, paths], capsys)
    assert code == 2 and "legs[0]" in err


def test_generate_bad_family_or_param_exits_2(tmp_path, capsys):
    out = tmp_path / "m.npy"
    code, _, err = run(["maps", "generate", "castle", "--out", out], capsys)
    assert code == 2 and "castle" in err
    code, _, err = run(["maps", "generate", "maze", "--param", "walls=3", "--out", out], capsys)
    assert code == 2 and "walls" in err
    code, _, err = run(["maps", "generate", "maze", "--out", tmp_path / "m.txt"], capsys)
    assert code == 2 and "--out" in err
    assert not out.exists()


@pytest.mark.parametrize("alg", ["astar", "prm", "prm-star", "prm-rebuild", "mira-prm",
                                 "uniform-prm", "feedback-only", "loo-inspection", "iapf", "rrt",
                                 "rrt-star", "mmd-rrt", "hg-prm", "le-hg-prm"])
def test_every_planner_runs_through_mira_plan(tmp_path, capsys, alg):
    map_path = MOVINGAI / "room" / "room-32-32-4.map"
    png = tmp_path / "p.png"
    code, out, _ = run(["plan", map_path, "--poses", "1,1;30,30;1,30;30,1", "--algorithm", alg,
                        "--ceiling", "60", "--seed", "3", "--json", "--plot", png], capsys)
    doc = json.loads(out)
    assert code == 0 and doc["algorithm"] == alg
    if doc["node_ceiling"] is not None:
        assert doc["node_ceiling"] == 60 and doc["nodes_resident_max"] <= 60
    assert doc["validated"] == doc["success"]
    assert png.exists()


def test_unknown_profile_exits_2(capsys):
    map_path = MOVINGAI / "room" / "room-32-32-4.map"
    code, _, err = run(["plan", map_path, "--poses", "1,1;30,30", "-a", "prm", "--profile",
                        "fast"], capsys)
    assert code == 2 and "unknown profile 'fast'" in err


def test_plan_with_a_closure_event(tmp_path, capsys):
    map_path = tmp_path / "gc.map"
    run(["maps", "generate", "gate-closure", "--out", map_path], capsys)
    _, poses, _ = run(["missions", "generate", map_path, "--pattern", "cross-zone",
                       "--targets", "6", "--seed", "2"], capsys)
    code, out, _ = run(["plan", map_path, "--poses", poses.strip(), "-a", "mira-prm",
                        "--close", "pcs-aisle:3", "--json"], capsys)
    doc = json.loads(out)
    assert code == 0 and doc["validated"]
    [event] = doc["events"]
    assert event["name"] == "pcs-aisle" and event["leg"] == 2
    assert event["method"] == "local-repair" and event["nodes_added"] < 420
    code, _, err = run(["plan", map_path, "--poses", poses.strip(), "-a", "mira-prm",
                        "--close", "pcs-aisle:99"], capsys)
    assert code == 2 and "LEG must be between 1 and 6" in err


def test_version(capsys):
    code, out, _ = run(["--version"], capsys)
    assert code == 0 and out.startswith("mira ")


# ------------------------------------------------------------------- the size budget (issue 12)


def test_huge_generated_map_is_refused_before_any_allocation(tmp_path, capsys):
    out = tmp_path / "m.npy"
    code, _, err = run(["maps", "generate", "random", "--height", "100000", "--width", "100000",
                        "--out", out], capsys)
    assert code == 2 and "16,777,216" in err and "--allow-large" in err and not out.exists()


def test_ceiling_above_the_free_cells_is_bad_input(tmp_path, capsys):
    grid = tmp_path / "g.npy"
    np.save(grid, np.ones((10, 12), dtype=bool))
    code, _, err = run(["plan", grid, "--poses", "1,1;8,10", "-a", "mira-prm", "--ceiling",
                        "1000000000"], capsys)
    assert code == 2 and "120 free cells" in err and len(err.strip().splitlines()) == 1


def test_absurd_target_count_is_bad_input(tmp_path, capsys):
    grid = tmp_path / "g.npy"
    np.save(grid, np.ones((10, 12), dtype=bool))
    code, _, err = run(["missions", "generate", grid, "--targets", "1000000000"], capsys)
    assert code == 2 and "--targets" in err
