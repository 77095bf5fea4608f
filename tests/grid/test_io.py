"""Tests for mira.grid.map_files: Moving AI, .npy, ROS YAML, PNG/PGM loaders, writers, closures."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from _paths import MOVINGAI_DIR
from PIL import Image

from mira.errors import InputError
from mira.grid import map_files as io
from mira.grid.map_files import (
    SUPPORTED_SUFFIXES,
    closures_path,
    load_closures,
    load_grid,
    save_closures,
    save_grid,
)
from mira.grid.occupancy import OccupancyGrid

MOVINGAI_MAPS = sorted(MOVINGAI_DIR.glob("**/*.map"))

# A 3 x 4 test pattern: True = free.
PATTERN = np.array(
    [[1, 1, 0, 1],
     [0, 1, 1, 1],
     [1, 0, 0, 1]], dtype=bool)


def _write(path: Path, text: str | bytes) -> Path:
    """Write a fixture file (bytes exactly as given)."""
    path.write_bytes(text.encode() if isinstance(text, str) else text)
    return path


def _header_dims(path: Path) -> tuple[int, int]:
    """(height, width) read independently from the header lines."""
    dims = {}
    for line in path.read_bytes().decode().splitlines()[:4]:
        key, _, value = line.strip().partition(" ")
        if key in ("height", "width"):
            dims[key] = int(value)
    return dims["height"], dims["width"]


# --------------------------------------------------------------------------- Moving AI corpus


def test_movingai_corpus_present() -> None:
    assert len(MOVINGAI_MAPS) == 20


@pytest.mark.parametrize("path", MOVINGAI_MAPS, ids=lambda p: p.name)
def test_movingai_corpus_loads(path: Path) -> None:
    grid = load_grid(path)
    height, width = _header_dims(path)
    body = b"".join(path.read_bytes().splitlines()[4:])
    expected_free = sum(body.count(ch) for ch in (b".", b"G", b"S"))
    assert grid.shape == (height, width)
    assert grid.free_count == expected_free
    assert grid.name == path.stem
    assert grid.resolution is None
    assert grid.meta == {"source": str(path), "format": "movingai", "type": "octile"}


def test_movingai_quirky_files() -> None:
    assert load_grid(MOVINGAI_DIR / "game-dao" / "den520d.map").shape == (257, 256)
    assert not (MOVINGAI_DIR / "city" / "Berlin_1_256.map").read_bytes().endswith(b"\n")


def test_movingai_crlf_and_trailing_blank_lines(tmp_path: Path) -> None:
    text = "type octile\r\nheight 2\r\nwidth 3\r\nmap\r\n.@G\r\nSTW  \r\n\r\n   \r\n"
    grid = load_grid(_write(tmp_path / "crlf.map", text))
    assert grid.free.tolist() == [[True, False, True], [True, False, False]]


def test_movingai_all_terrain_and_no_final_newline(tmp_path: Path) -> None:
    text = "type octile\nheight 1\nwidth 7\nmap\n.GS@OTW"
    grid = load_grid(_write(tmp_path / "t.map", text))
    assert grid.free.tolist() == [[True, True, True, False, False, False, False]]


def test_movingai_suffix_case_insensitive(tmp_path: Path) -> None:
    grid = load_grid(_write(tmp_path / "UP.MAP", "type octile\nheight 1\nwidth 1\nmap\n.\n"))
    assert grid.free_count == 1 and grid.name == "UP"


MALFORMED_MAPS = [
    ("type octile\nheight x\nwidth 4\nmap\n....\n", "line 2: 'height' must be a positive integer"),
    ("type octile\nheight 0\nwidth 4\nmap\n", "line 2: 'height' must be a positive integer"),
    ("type octile\nheight 1\nwidth -4\nmap\n....\n", "line 3: 'width' must be a positive integer"),
    ("type octile\nheight 2\nwidth 4\nmap\n....\n...\n",
     "line 6: row 2 has 3 characters, expected 4"),
    ("type octile\nheight 2\nwidth 4\nmap\n....\n.....\n", "line 6: row 2 has 5 characters"),
    ("type octile\nheight 2\nwidth 4\nmap\n..Q.\n....\n",
     "line 5: unknown terrain character 'Q' at column 3"),
    ("type octile\nheight 3\nwidth 4\nmap\n....\n....\n", "expected 3 rows after 'map', found 2"),
    ("type octile\nheight 1\nwidth 4\nmap\n....\n....\n", "line 6: more than the 1 rows"),
    ("type octile\nheight 1\nwidth 4\nmap\n....\n\n@@@@\n", "line 6: more than the 1 rows"),
    ("type octile\nwidth 4\nmap\n....\n", "line 3: header has no 'height' line"),
    ("height 1\nwidth 4\nmap\n....\n", "line 3: header has no 'type' line"),
    ("type octile\nheight 1\nheight 1\nwidth 4\nmap\n....\n", "line 3: duplicate 'height'"),
    ("type octile\nheight 1\nwidth 4\nbogus\nmap\n....\n", "line 4: expected a header line"),
    ("type octile\nheight 1\nwidth 4\n", "line 3: file ends before the 'map' line"),
    ("", "line 1: file ends before the 'map' line"),
    ("\ntype octile\nheight 1\nwidth 4\nmap\n....\n", "line 1: expected a header line"),
    ("\x89PNG\r\n\x1a\n", "line 1: expected a header line"),
]


@pytest.mark.parametrize(("text", "message"), MALFORMED_MAPS)
def test_movingai_malformed(tmp_path: Path, text: str, message: str) -> None:
    path = _write(tmp_path / "bad.map", text)
    with pytest.raises(InputError) as exc:
        load_grid(path)
    assert str(exc.value).startswith(f"{path}: ")
    assert message in str(exc.value)


# --------------------------------------------------------------------------- round trips


@pytest.mark.parametrize("suffix", [".npy", ".map", ".NPY"])
@pytest.mark.parametrize("shape", [(3, 4), (1, 9), (7, 2), (5, 5)])
def test_round_trip(tmp_path: Path, suffix: str, shape: tuple[int, int]) -> None:
    free = np.random.default_rng(sum(shape)).random(shape) < 0.6
    grid = OccupancyGrid(free, name="g")
    path = tmp_path / f"rt{suffix}"
    save_grid(grid, path)
    loaded = load_grid(path)
    assert np.array_equal(loaded.free, free)
    assert loaded.name == "rt" and loaded.resolution is None
    assert loaded.digest() == grid.digest()


def test_map_writer_format(tmp_path: Path) -> None:
    path = tmp_path / "w.map"
    save_grid(OccupancyGrid(PATTERN), path)
    assert path.read_text() == "type octile\nheight 3\nwidth 4\nmap\n..@.\n@...\n.@@.\n"


def test_save_other_suffix_rejected(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"\.npy, \.map"):
        save_grid(OccupancyGrid(PATTERN), tmp_path / "g.png")


def test_save_failure_leaves_no_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def half_write(tmp: Path, free: np.ndarray) -> None:
        tmp.write_bytes(b"\x93NUMPY partial")
        raise OSError("disk full")

    monkeypatch.setattr(io, "_write_npy", half_write)
    with pytest.raises(OSError, match="disk full"):
        save_grid(OccupancyGrid(PATTERN), tmp_path / "g.npy")
    assert list(tmp_path.iterdir()) == []


def test_save_onto_directory_leaves_no_temp(tmp_path: Path) -> None:
    (tmp_path / "g.map").mkdir()
    with pytest.raises(OSError):
        save_grid(OccupancyGrid(PATTERN), tmp_path / "g.map")
    assert [p.name for p in tmp_path.iterdir()] == ["g.map"]
    assert (tmp_path / "g.map").is_dir()


def test_save_overwrites_atomically(tmp_path: Path) -> None:
    path = tmp_path / "g.map"
    save_grid(OccupancyGrid(np.ones((2, 2), bool)), path)
    save_grid(OccupancyGrid(PATTERN), path)
    assert np.array_equal(load_grid(path).free, PATTERN)
    assert [p.name for p in tmp_path.iterdir()] == ["g.map"]


# --------------------------------------------------------------------------- .npy


def test_npy_nonzero_is_free(tmp_path: Path) -> None:
    path = tmp_path / "a.npy"
    np.save(path, np.array([[0.0, 0.5], [-1.0, 0.0]]))
    grid = load_grid(path)
    assert grid.free.tolist() == [[False, True], [True, False]]
    assert grid.meta == {"source": str(path), "format": "npy"}


@pytest.mark.parametrize(
    ("array", "message"),
    [
        (np.zeros(4), "2D"),
        (np.zeros((2, 2, 2)), "2D"),
        (np.zeros((0, 3)), "non-empty"),
        (np.array([[1.0, np.nan]]), "NaN"),
        (np.array([["a", "b"]]), "dtype"),
        (np.array([[1 + 1j]]), "dtype"),
    ],
)
def test_npy_rejected(tmp_path: Path, array: np.ndarray, message: str) -> None:
    path = tmp_path / "bad.npy"
    np.save(path, array)
    with pytest.raises(InputError, match=message) as exc:
        load_grid(path)
    assert str(path) in str(exc.value)


def test_npy_object_dtype_rejected(tmp_path: Path) -> None:
    path = tmp_path / "obj.npy"
    np.save(path, np.array([[None, 1]], dtype=object), allow_pickle=True)
    with pytest.raises(InputError, match="obj.npy"):
        load_grid(path)


def test_npy_corrupt(tmp_path: Path) -> None:
    path = _write(tmp_path / "junk.npy", b"not an array")
    with pytest.raises(InputError, match="junk.npy"):
        load_grid(path)


# --------------------------------------------------------------------------- errors


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="map file not found: .*nope.map"):
        load_grid(tmp_path / "nope.map")


def test_directory_is_not_a_map(tmp_path: Path) -> None:
    (tmp_path / "d.map").mkdir()
    with pytest.raises(InputError, match="d.map"):
        load_grid(tmp_path / "d.map")


def test_unsupported_suffix(tmp_path: Path) -> None:
    with pytest.raises(InputError) as exc:
        load_grid(_write(tmp_path / "x.txt", "hi"))
    for suffix in SUPPORTED_SUFFIXES:
        assert suffix in str(exc.value)
    assert "x.txt" in str(exc.value)


def test_corrupt_image(tmp_path: Path) -> None:
    path = _write(tmp_path / "x.png", b"\x89PNG garbage")
    with pytest.raises(InputError, match="cannot read image '.*x.png'"):
        load_grid(path)


# --------------------------------------------------------------------------- images


def _grey_pattern() -> np.ndarray:
    """3 x 4 grey levels around the 128 threshold."""
    return np.array([[255, 128, 127, 200], [0, 250, 128, 255], [130, 10, 90, 128]], np.uint8)


def _write_pgm(path: Path, grey: np.ndarray, ascii_: bool) -> Path:
    """Write a P2 (ASCII) or P5 (binary) PGM by hand."""
    h, w = grey.shape
    if ascii_:
        rows = "\n".join(" ".join(str(v) for v in row) for row in grey)
        return _write(path, f"P2\n# test\n{w} {h}\n255\n{rows}\n")
    return _write(path, f"P5\n{w} {h}\n255\n".encode() + grey.tobytes())


@pytest.mark.parametrize("ascii_", [True, False], ids=["P2", "P5"])
def test_pgm_direct(tmp_path: Path, ascii_: bool) -> None:
    grey = _grey_pattern()
    grid = load_grid(_write_pgm(tmp_path / "m.pgm", grey, ascii_))
    assert np.array_equal(grid.free, grey >= 128)
    assert grid.meta["format"] == "image" and grid.name == "m"


def test_png_direct_grey_rgb_rgba(tmp_path: Path) -> None:
    grey = _grey_pattern()
    Image.fromarray(grey, "L").save(tmp_path / "l.png")
    rgb = np.stack([grey, grey, grey], axis=2)
    Image.fromarray(rgb, "RGB").save(tmp_path / "rgb.png")
    rgba = np.dstack([rgb, np.zeros_like(grey)])  # fully transparent: alpha is ignored
    Image.fromarray(rgba, "RGBA").save(tmp_path / "rgba.png")
    for name in ("l.png", "rgb.png", "rgba.png"):
        assert np.array_equal(load_grid(tmp_path / name).free, grey >= 128), name


def test_png_colour_is_channel_mean(tmp_path: Path) -> None:
    rgb = np.array([[[255, 0, 130], [255, 0, 128]]], np.uint8)  # means 128.33, 127.67
    Image.fromarray(rgb, "RGB").save(tmp_path / "c.png")
    assert load_grid(tmp_path / "c.png").free.tolist() == [[True, False]]


def test_png_16bit(tmp_path: Path) -> None:
    grey16 = np.array([[0, 65535, 32767, 33000]], np.uint16)
    Image.fromarray(grey16).save(tmp_path / "d.png")
    assert load_grid(tmp_path / "d.png").free.tolist() == [[False, True, False, True]]


# --------------------------------------------------------------------------- ROS YAML


def _ros(tmp_path: Path, grey: np.ndarray, extra: str = "", image: str = "img/m.pgm",
         yaml_name: str = "m.yaml") -> Path:
    """Write a PGM/PNG image under tmp_path and a map_server YAML pointing at it."""
    img = tmp_path / image
    img.parent.mkdir(parents=True, exist_ok=True)
    if img.suffix == ".pgm":
        _write_pgm(img, grey, ascii_=False)
    else:
        Image.fromarray(grey).save(img)
    text = f"image: {image}\nresolution: 0.05\norigin: [-1.5, 2.0, 0.0]\n{extra}"
    return _write(tmp_path / yaml_name, text)


# v = 254 -> p 0.004 free; 0 -> 1.0 occupied; 205 -> p 0.196 (not < 0.196) unknown;
# 200 -> p 0.216 unknown; 210 -> p 0.176 free; 100 -> p 0.608 unknown; 80 -> 0.686 occupied.
ROS_GREY = np.array([[254, 0, 205], [200, 210, 100], [80, 255, 254]], np.uint8)


def test_ros_trinary_defaults(tmp_path: Path) -> None:
    path = _ros(tmp_path, ROS_GREY)
    grid = load_grid(path)
    assert grid.free.tolist() == [[True, False, False], [False, True, False],
                                  [False, True, True]]
    assert grid.resolution == 0.05
    assert grid.name == "m"
    assert grid.meta["format"] == "ros"
    assert grid.meta["source"] == str(path)
    assert grid.meta["origin"] == [-1.5, 2.0, 0.0]
    assert grid.meta["image"] == str(tmp_path / "img" / "m.pgm")
    assert grid.meta["mode"] == "trinary" and grid.meta["negate"] is False


def test_ros_trinary_negate(tmp_path: Path) -> None:
    grid = load_grid(_ros(tmp_path, ROS_GREY, "negate: 1\n"))
    p = ROS_GREY / 255.0
    assert np.array_equal(grid.free, p < 0.196)
    assert grid.free.tolist() == [[False, True, False], [False, False, False],
                                  [False, False, False]]


def test_ros_thresholds_honoured(tmp_path: Path) -> None:
    # With free_thresh 0.5, v = 200 (p 0.216) and v = 205 become free; v = 100 (p 0.608)
    # stays between the thresholds and is blocked.
    grid = load_grid(_ros(tmp_path, ROS_GREY, "free_thresh: 0.5\noccupied_thresh: 0.9\n"))
    assert grid.free.tolist() == [[True, False, True], [True, True, False],
                                  [False, True, True]]
    assert grid.meta["free_thresh"] == 0.5 and grid.meta["occupied_thresh"] == 0.9


def test_ros_png_image_and_yml_suffix(tmp_path: Path) -> None:
    grid = load_grid(_ros(tmp_path, ROS_GREY, image="m.png", yaml_name="m.yml"))
    assert grid.free.tolist() == [[True, False, False], [False, True, False],
                                  [False, True, True]]


def test_ros_relative_to_yaml_dir_not_cwd(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    sub = tmp_path / "maps"
    sub.mkdir()
    path = _ros(sub, ROS_GREY, image="m.pgm")
    monkeypatch.chdir(tmp_path)
    assert load_grid(Path("maps") / path.name).free_count == 4


def test_ros_absolute_image(tmp_path: Path) -> None:
    (tmp_path / "elsewhere").mkdir()
    _write_pgm(tmp_path / "elsewhere" / "a.pgm", ROS_GREY, ascii_=True)
    path = _write(tmp_path / "a.yaml", f"image: {tmp_path / 'elsewhere' / 'a.pgm'}\n"
                  "resolution: 0.1\norigin: [0, 0, 0]\n")
    assert load_grid(path).free_count == 4


def test_ros_colour_averaged(tmp_path: Path) -> None:
    rgb = np.array([[[254, 254, 254], [255, 255, 0]]], np.uint8)  # means 254 and 170
    Image.fromarray(rgb, "RGB").save(tmp_path / "c.png")
    path = _write(tmp_path / "c.yaml", "image: c.png\nresolution: 1\norigin: [0, 0, 0]\n")
    assert load_grid(path).free.tolist() == [[True, False]]


def test_ros_scale_transparent_is_unknown(tmp_path: Path) -> None:
    rgba = np.array([[[255, 255, 255, 255], [255, 255, 255, 0], [0, 0, 0, 255]]], np.uint8)
    Image.fromarray(rgba, "RGBA").save(tmp_path / "s.png")
    base = "image: s.png\nresolution: 1\norigin: [0, 0, 0]\n"
    scale = load_grid(_write(tmp_path / "s.yaml", base + "mode: scale\n"))
    trinary = load_grid(_write(tmp_path / "t.yaml", base))
    assert scale.free.tolist() == [[True, False, False]]
    assert trinary.free.tolist() == [[True, True, False]]


def test_ros_raw(tmp_path: Path) -> None:
    grey = np.array([[0, 19, 20, 50], [64, 65, 100, 255]], np.uint8)
    grid = load_grid(_ros(tmp_path, grey, "mode: raw\n"))
    assert grid.free.tolist() == [[True, True, False, False], [False, False, False, False]]


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ("resolution: 0.05\norigin: [0, 0, 0]\n", "image"),
        ("image: img/m.pgm\norigin: [0, 0, 0]\n", "resolution"),
        ("image: img/m.pgm\nresolution: 0.05\n", "origin"),
        ("image: img/m.pgm\nresolution: fine\norigin: [0, 0, 0]\n", "resolution"),
        ("image: img/m.pgm\nresolution: -1\norigin: [0, 0, 0]\n", "resolution"),
        ("image: img/m.pgm\nresolution: 0.05\norigin: [0, 0]\n", "origin"),
        ("image: img/m.pgm\nresolution: 0.05\norigin: [0, a, 0]\n", "origin"),
        ("image: img/m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 2\n", "negate"),
        ("image: img/m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nmode: fuzzy\n", "mode"),
        ("image: img/m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nfree_thresh: 1.5\n",
         "free_thresh"),
        ("image: img/m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\noccupied_thresh: 0.1\n",
         "occupied_thresh"),
        ("image: [1]\nresolution: 0.05\norigin: [0, 0, 0]\n", "image"),
    ],
)
def test_ros_bad_keys(tmp_path: Path, text: str, key: str) -> None:
    _ros(tmp_path, ROS_GREY)
    path = _write(tmp_path / "bad.yaml", text)
    with pytest.raises(InputError) as exc:
        load_grid(path)
    assert "bad.yaml" in str(exc.value)
    assert f"'{key}'" in str(exc.value)


def test_ros_missing_image_file(tmp_path: Path) -> None:
    path = _write(tmp_path / "m.yaml", "image: gone.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    with pytest.raises(InputError, match="image file not found: .*gone.pgm") as exc:
        load_grid(path)
    assert "m.yaml" in str(exc.value)


@pytest.mark.parametrize("text", ["image: [unclosed\n", "- a\n- b\n", ""])
def test_ros_unparsable_yaml(tmp_path: Path, text: str) -> None:
    with pytest.raises(InputError, match="bad.yaml"):
        load_grid(_write(tmp_path / "bad.yaml", text))


# --------------------------------------------------------------------------- closures


def test_closures_path(tmp_path: Path) -> None:
    assert closures_path(tmp_path / "a.b.map") == tmp_path / "a.b.closures.json"
    assert closures_path("maps/x.yaml") == Path("maps/x.closures.json")


def test_closures_round_trip(tmp_path: Path) -> None:
    map_path = tmp_path / "m.map"
    closures = {"door": np.array([[0, 1], [2, 3]]), "empty": np.zeros((0, 2), int),
                "hall": np.array([[1, 0]], dtype=np.int32)}
    save_closures(closures, map_path)
    loaded = load_closures(map_path, shape=(3, 4))
    assert list(loaded) == ["door", "empty", "hall"]
    for name, cells in closures.items():
        assert loaded[name].dtype == np.int64 and loaded[name].shape == (len(cells), 2)
        assert np.array_equal(loaded[name], cells)
    assert [p.name for p in tmp_path.iterdir()] == ["m.closures.json"]


def test_closures_absent(tmp_path: Path) -> None:
    assert load_closures(tmp_path / "m.map") == {}


def test_closures_empty_dict_round_trip(tmp_path: Path) -> None:
    save_closures({}, tmp_path / "m.map")
    assert load_closures(tmp_path / "m.map") == {}


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("{not json", "cannot read"),
        ("[[0, 1]]", "JSON object"),
        ('{"door": [[0, 1], [2]]}', "'door'"),
        ('{"door": [[0, 1.5]]}', "'door'"),
        ('{"door": [[true, 1]]}', "'door'"),
        ('{"door": {"r": 0}}', "'door'"),
        ('{"door": [[-1, 0]]}', "'door'"),
        ('{"door": [[0, 1]], "door": [[1, 1]]}', "duplicate"),
    ],
)
def test_closures_malformed(tmp_path: Path, text: str, fragment: str) -> None:
    _write(tmp_path / "m.closures.json", text)
    with pytest.raises(InputError) as exc:
        load_closures(tmp_path / "m.map")
    assert "m.closures.json" in str(exc.value)
    assert fragment in str(exc.value)


def test_closures_out_of_bounds(tmp_path: Path) -> None:
    _write(tmp_path / "m.closures.json", '{"door": [[0, 0]], "gate": [[2, 4]]}')
    assert len(load_closures(tmp_path / "m.map")["gate"]) == 1  # no shape: no bound check
    with pytest.raises(InputError, match=r"m\.closures\.json.*'gate'.*outside a 3x4 map"):
        load_closures(tmp_path / "m.map", shape=(3, 4))


def test_save_closures_rejects_bad_cells(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="'door'"):
        save_closures({"door": np.array([[0.5, 1.0]])}, tmp_path / "m.map")
    with pytest.raises(InputError, match="'door'"):
        save_closures({"door": np.array([1, 2, 3])}, tmp_path / "m.map")
    assert not closures_path(tmp_path / "m.map").exists()


def test_public_api_names() -> None:
    assert SUPPORTED_SUFFIXES == (".npy", ".map", ".yaml", ".yml", ".png", ".pgm")
    for name in ("load_grid", "save_grid", "closures_path", "save_closures", "load_closures"):
        assert callable(getattr(io, name))
