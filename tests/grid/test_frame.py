"""The ROS map frame (mira.grid.frame) and `mira plan/verify --frame world`.

Every expected value is computed by hand from the map_server conventions: `origin` is the
lower-left corner of the image's lower-left pixel, y points up, image row 0 is the top, cell
centres lie at (i + 0.5) res, and a world point belongs to the half-open cell square holding it.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from _cli import run
from PIL import Image

from mira.errors import InputError
from mira.grid.frame import (
    MapFrame,
    cells_from_world,
    parse_world_poses,
    world_poses_to_cells,
)
from mira.grid.map_files import load_grid
from mira.grid.occupancy import OccupancyGrid

# 3 rows x 5 columns, 0.5 m cells, lower-left corner at (2, -1): x in [2, 4.5), y in [-1, 0.5)
FRAME = MapFrame(resolution=0.5, origin_x=2.0, origin_y=-1.0, height=3, width=5)

HAND = [  # (row, col) -> centre (x, y), by hand
    ((0, 0), (2.25, 0.25)),     # top-left pixel of the image
    ((2, 0), (2.25, -0.75)),    # lower-left pixel: the origin's cell
    ((2, 4), (4.25, -0.75)),
    ((0, 4), (4.25, 0.25)),
    ((1, 2), (3.25, -0.25)),
]


@pytest.mark.parametrize(("cell", "xy"), HAND)
def test_cell_centres_by_hand(cell, xy):
    assert FRAME.cell_to_world(*cell) == pytest.approx(xy, abs=1e-12)
    assert FRAME.world_to_cell(*xy) == cell


@pytest.mark.parametrize(("xy", "cell"), [
    ((2.0, -1.0), (2, 0)),          # the origin itself: lower-left corner of the last row
    ((4.49, 0.49), (0, 4)),         # just inside the top-right corner
    ((2.5, -0.5), (1, 1)),          # on a corner: the right and upper cell
    ((2.5, -0.9), (2, 1)),          # on a vertical edge: the right cell
    ((2.1, 0.0), (0, 0)),           # on a horizontal edge: the upper cell
    ((4.5, 0.0), (0, 5)),           # the right border: off the grid
    ((3.0, 0.5), (-1, 2)),          # the top border: off the grid
    ((1.99, -1.01), (3, -1)),       # below and left of the origin
])
def test_world_points_fall_in_the_half_open_cell(xy, cell):
    assert FRAME.world_to_cell(*xy) == cell
    inside = 0 <= cell[0] < 3 and 0 <= cell[1] < 5
    assert bool(FRAME.contains(np.array([xy]))[0]) == inside


def test_round_trip_every_cell_and_random_points():
    cells = np.array([(r, c) for r in range(3) for c in range(5)])
    assert (FRAME.world_to_cells(FRAME.cells_to_world(cells)) == cells).all()
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(2.0, 4.5, 500), rng.uniform(-1.0, 0.5, 500)])
    centres = FRAME.cells_to_world(FRAME.world_to_cells(pts))
    assert (np.abs(centres - pts) <= 0.25 + 1e-12).all()      # within half a cell
    assert FRAME.contains(pts).all()


def test_decimal_edges_land_on_the_edge_they_name():
    frame = MapFrame(0.05, 0.0, 0.0, 100, 100)
    assert 0.15 / 0.05 < 3                                      # float rounding, below 3
    assert frame.world_to_cell(0.15, 0.05) == (98, 3)           # c = 3, v = 1 -> r = 98


def test_a_large_non_square_frame_round_trips_at_ros_scale():
    frame = MapFrame(0.05, -7.14, -7.83, 307, 604)              # nav2 depot's numbers
    assert frame.cell_to_world(150, 142) == pytest.approx((-0.015, -0.005), abs=1e-12)
    assert frame.world_to_cell(0.0, 0.0) == (150, 142)
    assert frame.world_to_cell(-7.14, -7.83) == (306, 0)
    cells = np.array([(r, c) for r in range(0, 307, 7) for c in range(0, 604, 11)])
    assert (frame.world_to_cells(frame.cells_to_world(cells)) == cells).all()
    assert frame.extent_text() == "x in [-7.14, 23.06), y in [-7.83, 7.52) m"


def test_yaw_rotates_the_grid_about_the_origin():
    frame = MapFrame(1.0, 1.0, 2.0, 2, 3, yaw=math.pi / 2)
    # cell (1, 0): grid axes (0.5, 0.5), turned 90 degrees counter-clockwise: (-0.5, 0.5)
    assert frame.cell_to_world(1, 0) == pytest.approx((0.5, 2.5), abs=1e-12)
    # cell (0, 2): grid axes (2.5, 1.5) -> (-1.5, 2.5)
    assert frame.cell_to_world(0, 2) == pytest.approx((-0.5, 4.5), abs=1e-12)
    assert frame.world_to_cell(0.5, 2.5) == (1, 0)
    assert frame.world_to_cell(-0.5, 4.5) == (0, 2)
    # right of the origin in the world = grid axes (0.5, -0.5): below the grid, off it
    assert frame.world_to_cell(1.5, 2.5) == (2, 0)
    assert not frame.contains(np.array([[1.5, 2.5]]))[0]
    cells = np.array([(r, c) for r in range(2) for c in range(3)])
    assert (frame.world_to_cells(frame.cells_to_world(cells)) == cells).all()
    assert "rotated by yaw" in frame.extent_text()


def test_bad_frames_are_refused():
    for kwargs in ({"resolution": 0.0}, {"resolution": math.nan}, {"height": 0},
                   {"origin_x": math.inf}):
        args = {"resolution": 1.0, "origin_x": 0.0, "origin_y": 0.0, "height": 2, "width": 2,
                **kwargs}
        with pytest.raises(ValueError):
            MapFrame(**args)


@pytest.mark.parametrize(("text", "expected"), [
    ("1.5,-2; .5 , 3e-1;", [[1.5, -2.0], [0.5, 0.3]]),
    ("+0,0", [[0.0, 0.0]]),
])
def test_parse_world_poses(text, expected):
    assert parse_world_poses(text).tolist() == expected


@pytest.mark.parametrize("text", ["", " ; ", "1,2,3", "a,b", "1;2", "nan,1", "inf,0",
                                  "1e999,0", "1,,2", "0x1,2"])
def test_malformed_world_poses_are_one_input_error(text):
    with pytest.raises(InputError) as exc:
        parse_world_poses(text)
    assert str(exc.value).startswith("--poses:") and "\n" not in str(exc.value)


def test_a_pose_off_the_map_names_the_extent():
    with pytest.raises(InputError) as exc:
        world_poses_to_cells(FRAME, np.array([[2.2, 0.2], [4.5, 0.0]]))
    assert str(exc.value) == ("--poses: pose 1 at (4.5, 0) m is outside the map "
                              "(x in [2, 4.5), y in [-1, 0.5) m)")


def _ros_map(tmp_path, pixels: np.ndarray, resolution: float, origin: list) -> str:
    """A ROS map_server map (PGM + YAML) of `pixels` (255 free, 0 occupied); its YAML path."""
    Image.fromarray(pixels.astype(np.uint8)).save(tmp_path / "m.pgm")
    (tmp_path / "m.yaml").write_text(f"image: m.pgm\nresolution: {resolution}\n"
                                     f"origin: {origin}\nnegate: 0\noccupied_thresh: 0.65\n"
                                     "free_thresh: 0.196\n")
    return str(tmp_path / "m.yaml")


def test_loaded_ros_map_frame_and_image_row_zero_on_top(tmp_path):
    pixels = np.full((3, 5), 255)
    pixels[0, 4] = 0                                    # the image's top-right pixel
    grid = load_grid(_ros_map(tmp_path, pixels, 0.5, [2.0, -1.0, 0.0]))
    assert MapFrame.of_grid(grid) == FRAME
    assert grid.free.sum() == 14 and not grid.free[0, 4]
    assert FRAME.world_to_cell(4.25, 0.25) == (0, 4)                # top right in the world
    with pytest.raises(InputError, match="has no resolution and origin"):
        MapFrame.of_grid(OccupancyGrid(np.ones((3, 5), dtype=bool)))


def test_cells_from_world_for_definitions(tmp_path):
    grid = load_grid(_ros_map(tmp_path, np.full((3, 5), 255), 0.5, [2.0, -1.0, 0.0]))
    assert cells_from_world(grid, "2.25,0.25;4.25,-0.75").tolist() == [[0, 0], [2, 4]]
    assert cells_from_world(grid, [[2.25, 0.25], (4, -1)]).tolist() == [[0, 0], [2, 4]]
    for bad, match in ((["1,2"], "item 0"), ([[1, True]], "item 0"), ("x", "item 1"),
                       ([[9.0, 9.0]], "outside the map")):
        with pytest.raises(InputError, match=match) as exc:
            cells_from_world(grid, bad, source="exp.yaml: poses")
        assert str(exc.value).startswith("exp.yaml: poses:")
    with pytest.raises(InputError, match="has no resolution"):
        cells_from_world(OccupancyGrid(np.ones((3, 5), dtype=bool)), "0,0")


# --------------------------------------------------------------------------- the CLI


@pytest.fixture
def room(tmp_path):
    """A 12 x 20 room at 0.25 m, origin (-1, 3), with a wall across columns 9-10 except at the
    bottom rows; returns (yaml path, frame)."""
    pixels = np.full((12, 20), 255)
    pixels[:9, 9:11] = 0
    path = _ros_map(tmp_path, pixels, 0.25, [-1.0, 3.0, 0.0])
    return path, MapFrame(0.25, -1.0, 3.0, 12, 20)


def _json(capsys, argv):
    code, out, err = run(argv, capsys)
    assert code == 0, err
    return json.loads(out)


def test_plan_in_the_world_frame_is_the_plan_in_cells(room, capsys, tmp_path):
    path, frame = room
    cells = [(1, 1), (1, 18), (10, 2)]
    # by hand: x = -1 + (c + 0.5) 0.25, y = 3 + (12 - r - 0.5) 0.25
    xy = [(-0.625, 5.625), (3.625, 5.625), (-0.375, 3.375)]
    assert [frame.cell_to_world(*c) for c in cells] == xy         # exact in binary
    world = ";".join(f"{x},{y}" for x, y in xy)
    by_cells = _json(capsys, ["plan", path, "--poses", "1,1;1,18;10,2", "--json"])
    by_world = _json(capsys, ["plan", path, "--poses", world, "--frame", "world", "--json"])
    assert by_world["legs"] == by_cells["legs"] and by_world["poses"] == by_cells["poses"]
    assert by_world["frame"] == "world" and "frame" not in by_cells
    assert by_world["map_frame"] == {"resolution": 0.25, "origin": [-1.0, 3.0, 0.0],
                                     "height": 12, "width": 20}
    assert by_world["poses_m"] == [list(p) for p in xy]
    assert by_world["legs_m"] == [[list(p) for p in frame.cells_to_world(leg)]
                                  for leg in by_cells["legs"]]
    for key in ("path_length", "reference_length", "validated_path_length", "min_clearance"):
        assert by_world[f"{key}_m"] == pytest.approx(by_cells[key] * 0.25)
    for leg_w, leg_c in zip(by_world["leg_results"], by_cells["leg_results"], strict=True):
        assert leg_w["length_m"] == pytest.approx(leg_c["length"] * 0.25)
    # any point of a cell gives that cell: the corner of the pose cells' squares
    corners = ";".join(f"{-1 + c * 0.25},{3 + (11 - r) * 0.25}" for r, c in cells)
    again = _json(capsys, ["plan", path, "--poses", corners, "--frame", "world", "--json"])
    assert again["poses"] == by_cells["poses"]
    code, out, _ = run(["plan", path, "--poses", world, "--frame", "world"], capsys)
    assert code == 0 and "metres:" in out and " m (A* reference" in out


def test_world_paths_file_round_trips_through_verify(room, capsys, tmp_path):
    path, frame = room
    out = tmp_path / "paths.json"
    code, _, err = run(["plan", path, "--poses", "-0.625,5.625;3.625,5.625", "--frame",
                        "world", "--out", out], capsys)
    assert code == 0, err
    doc = json.loads(out.read_text())
    assert doc["frame"] == "world" and doc["poses"] == [[-0.625, 5.625], [3.625, 5.625]]
    rep = _json(capsys, ["verify", path, out, "--frame", "world", "--json"])
    assert rep["valid"] and rep["frame"] == "world"
    assert rep["path_length_m"] == pytest.approx(rep["path_length"] * 0.25)
    code, _, err = run(["verify", path, out], capsys)                 # cells expected
    assert code == 2 and "--frame world" in err and len(err.strip().splitlines()) == 1
    # waypoints anywhere inside their cells validate as those cells
    doc["legs"][0] = [[p[0] + 0.1, p[1] - 0.1] for p in doc["legs"][0]]
    doc["poses"] = [[p[0] - 0.1, p[1] + 0.1] for p in doc["poses"]]
    out.write_text(json.dumps(doc))
    assert _json(capsys, ["verify", path, out, "--frame", "world", "--json"])["valid"]
    # a waypoint off the map is an invalid path (exit 1), as in cells, not bad input
    doc["legs"][0].insert(1, [-1.5, 5.6])
    out.write_text(json.dumps(doc))
    code, got, _ = run(["verify", path, out, "--frame", "world", "--json"], capsys)
    assert code == 1 and json.loads(got)["out_of_bounds_cells"] > 0
    out.write_text(json.dumps({**doc, "frame": "cells"}))
    code, _, err = run(["verify", path, out, "--frame", "world"], capsys)
    assert code == 2 and "not \"world\"" in err
    out.write_text(json.dumps({"poses": [[0, 0], ["a", 1]], "legs": []}))
    code, _, err = run(["verify", path, out, "--frame", "world"], capsys)
    assert code == 2 and "'poses': item 1" in err


@pytest.mark.parametrize(("argv", "message"), [
    (["--poses", "-0.625,5.625;4.0,5.6"], "pose 1 at (4, 5.6) m is outside the map (x in "
                                          "[-1, 4), y in [3, 6) m)"),
    (["--poses", "-0.625,5.625;1.4,5.6"], "is in an obstacle (cell centres of the world poses"),
    (["--poses", "-0.625,5.625;x"], "item 2 'x' is not 'x,y'"),
    (["--poses", "0,0", "--frame", "metres"], "--frame 'metres': expected one of cells, world"),
])
def test_world_frame_bad_input_is_one_line(room, capsys, argv, message):
    path, _ = room
    frame = [] if "--frame" in argv else ["--frame", "world"]
    code, out, err = run(["plan", path, *argv, *frame], capsys)
    assert code == 2 and out == ""
    assert message in err and len(err.strip().splitlines()) == 1, err


def test_world_frame_needs_a_map_with_resolution_and_origin(tmp_path, capsys):
    code, _, err = run(["maps", "generate", "rooms", "--seed", "1", "--out",
                        tmp_path / "r.map"], capsys)
    assert code == 0, err
    for argv in (["plan", tmp_path / "r.map", "--poses", "1,1;2,2"],
                 ["verify", tmp_path / "r.map", tmp_path / "none.json"]):
        code, _, err = run([*argv, "--frame", "world"], capsys)
        assert code == 2 and "has no resolution and origin" in err, err
        assert len(err.strip().splitlines()) == 1
