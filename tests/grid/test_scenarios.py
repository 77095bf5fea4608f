"""Moving AI scenario files: parsing, checks against the paired map, selection, rendering."""

from __future__ import annotations

import numpy as np
import pytest

from mira.errors import InputError
from mira.grid.scenarios import (
    HOG_ROOT_TWO,
    check_scenario,
    load_scenario,
    published,
    read_scenario,
    select_lines,
)

FREE = np.ones((4, 6), dtype=bool)          # 4 rows (height), 6 columns (width)
FREE[1, 2] = False                           # the obstacle at x = 2, y = 1


def _line(bucket=0, name="tiny.map", w=6, h=4, sx=0, sy=0, gx=5, gy=3, opt="5.24264069"):
    return "\t".join(str(v) for v in (bucket, name, w, h, sx, sy, gx, gy, opt))


def _scen(tmp_path, *lines, header="version 1"):
    path = tmp_path / "tiny.map.scen"
    path.write_text("\n".join([header, *lines]) + "\n\n")
    return path


def _error(fn) -> str:
    with pytest.raises(InputError) as info:
        fn()
    msg = str(info.value)
    assert "\n" not in msg
    return msg


def test_reads_lines_in_file_order_with_row_col_cells(tmp_path):
    path = _scen(tmp_path, _line(), _line(bucket=1, sx=1, sy=2, gx=4, gy=0, opt="4.82842712"))
    scen = load_scenario(path, FREE, "maps/x/tiny.map")
    assert [s.line for s in scen.lines] == [2, 3]
    assert scen.lines[1].start == (2, 1) and scen.lines[1].goal == (0, 4)
    assert scen.lines[1].optimum == pytest.approx(4.82842712) and scen.buckets() == [0, 1]
    assert scen.line(3).bucket == 1


def test_another_map_names_file_line_field_and_allowed(tmp_path):
    path = _scen(tmp_path, _line(), _line(name="maps/dao/other.map"))
    msg = _error(lambda: load_scenario(path, FREE, "tiny.map"))
    assert msg.startswith(f"{path}: line 3: field 'map':") and "'tiny.map'" in msg
    assert "allowed: tiny.map" in msg


@pytest.mark.parametrize("changes, field, allowed", [
    ({"sx": 6}, "start x", "allowed 0..5"),
    ({"gy": 4}, "goal y", "allowed 0..3"),
    ({"w": 7}, "map width", "allowed: 6"),
    ({"h": 5}, "map height", "allowed: 4"),
])
def test_out_of_bounds_and_size_mismatch(tmp_path, changes, field, allowed):
    path = _scen(tmp_path, _line(**changes))
    msg = _error(lambda: load_scenario(path, FREE, "tiny.map"))
    assert msg.startswith(f"{path}: line 2: field '{field}':") and allowed in msg


@pytest.mark.parametrize("which, changes", [("start", {"sx": 2, "sy": 1}),
                                            ("goal", {"gx": 2, "gy": 1})])
def test_start_or_goal_on_an_obstacle(tmp_path, which, changes):
    path = _scen(tmp_path, _line(**changes))
    msg = _error(lambda: load_scenario(path, FREE, "tiny.map"))
    assert msg.startswith(f"{path}: line 2: fields '{which} x', '{which} y':")
    assert "(2, 1) is an obstacle" in msg and "allowed: a passable cell" in msg


@pytest.mark.parametrize("line, fragment", [
    ("0\ttiny.map\t6\t4\t0\t0\t5", "expected 9 tab-separated fields"),
    (_line(sx="a"), "field 'start x': must be an integer >= 0, got 'a'"),
    (_line(sx=-1), "field 'start x': must be an integer >= 0, got -1"),
    (_line(w=0), "field 'map width': must be an integer >= 1"),
    (_line(bucket="1.5"), "field 'bucket': must be an integer >= 0"),
    (_line(opt="-3"), "field 'optimal length': must be a finite number >= 0"),
    (_line(opt="nan"), "field 'optimal length': must be a finite number >= 0"),
])
def test_malformed_lines(tmp_path, line, fragment):
    path = _scen(tmp_path, _line(), line)
    msg = _error(lambda: read_scenario(path))
    assert msg.startswith(f"{path}: line 3: ") and fragment in msg


def test_header_and_empty_file(tmp_path):
    msg = _error(lambda: read_scenario(_scen(tmp_path, _line(), header="version 2")))
    assert "line 1: expected the header 'version 1'" in msg
    assert "no scenario problem" in _error(lambda: read_scenario(_scen(tmp_path)))
    assert read_scenario(_scen(tmp_path, _line(), header="version 1.0")).lines


def test_select_first_lines_per_bucket_in_the_order_listed(tmp_path):
    lines = [_line(bucket=b, sx=i) for i, b in enumerate([0, 1, 0, 1, 1, 2])]
    scen = read_scenario(_scen(tmp_path, *lines))
    picked = select_lines(scen, (1, 0), 2)
    assert [(s.bucket, s.line) for s in picked] == [(1, 3), (1, 5), (0, 2), (0, 4)]
    assert len(select_lines(scen, None, None)) == 6
    assert "bucket 7: no line has it (allowed: buckets 0..2" in _error(
        lambda: select_lines(scen, (7,), 1))
    assert "bucket 2: has 1 line(s), per_bucket asks for 2" in _error(
        lambda: select_lines(scen, (2,), 2))


def test_check_accepts_backslash_map_paths(tmp_path):
    scen = read_scenario(_scen(tmp_path, _line(name="maps\\dao\\tiny.map")))
    check_scenario(scen, FREE, "tiny.map")


def test_published_rendering():
    # 8 fixed decimals in double precision (MAPF files)
    assert published(1, 1, "2.41421356") == 2.41421356
    # HOG single-agent files: 6 significant digits with float32 sqrt(2) diagonals
    # (100 + 96 sqrt 2 = 235.7645019...; HOG prints 235.764)
    assert published(100, 96, "235.764") == 235.764
    assert f"{100 + 96 * 2 ** 0.5:.6g}" == "235.765"
    assert HOG_ROOT_TWO == float(np.float32(2 ** 0.5)) != 2 ** 0.5
