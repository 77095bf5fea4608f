"""Map file loaders and writers: .npy, Moving AI .map, ROS map_server YAML + image, PNG/PGM.

Every loader returns an `OccupancyGrid` whose `name` is the file stem and whose `meta` holds
`{"source": str(path), "format": ...}` plus format extras. Formats (`meta["format"]`):

- `npy`: a 2D numeric or bool array; nonzero / True = free.
- `movingai`: Moving AI `.map`; `.`, `G`, `S` are free, `@`, `O`, `T`, `W` blocked.
  Error messages give 1-based line, row and column numbers (as an editor shows them).
- `ros`: ROS map_server YAML naming an image (relative to the YAML's folder, or absolute).
  Colour is averaged to grey v; trinary/scale use p = (255 - v) / 255 (v / 255 with
  `negate`): free iff p < free_thresh, occupied iff p > occupied_thresh, else unknown. `scale`
  also makes any transparent pixel unknown; trinary ignores alpha (map_server's code averages
  it in, its docs do not say so). `raw` reads v as the occupancy value (0-100, `negate` does
  not apply, as documented): free iff v < 100 * free_thresh. Unknown counts as blocked.
  The grid keeps `resolution` and `meta["origin"]` ([x, y, yaw]); row 0 is the image's top
  row. `mira.grid.frame.MapFrame.of_grid` turns them into the map frame (metres, y up).
- `image`: a PNG/PGM read directly: channel mean 0-255, free iff mean >= 128 (dark =
  obstacle); alpha is ignored.

Closures (map updates: named sets of cells that become blocked) live in a JSON sidecar next
to the map, `<map path without suffix>.closures.json`: `{"event": [[r, c], ...], ...}`.
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from PIL import Image

from mira.errors import InputError
from mira.grid.occupancy import OccupancyGrid
from mira.util.atomic import write_atomic, write_text_atomic
from mira.util.numbers import is_int

SUPPORTED_SUFFIXES: tuple[str, ...] = (".npy", ".map", ".yaml", ".yml", ".png", ".pgm")
SAVE_SUFFIXES: tuple[str, ...] = (".npy", ".map")

MOVINGAI_FREE = frozenset(".GS")
MOVINGAI_BLOCKED = frozenset("@OTW")
MOVINGAI_TERRAIN = MOVINGAI_FREE | MOVINGAI_BLOCKED
IMAGE_FREE_THRESHOLD = 128
ROS_MODES = ("trinary", "scale", "raw")
_POSITIVE_INT = re.compile(r"[0-9]+")


# --------------------------------------------------------------------------- dispatch


def load_grid(path: str | os.PathLike) -> OccupancyGrid:
    """Load a map file, choosing the reader by suffix (case-insensitive)."""
    path = Path(path)
    reader = _READERS.get(path.suffix.lower())
    if reader is None:
        raise InputError(
            f"unsupported map file suffix {path.suffix or '(none)'!r} for '{path}'; "
            f"supported: {', '.join(SUPPORTED_SUFFIXES)}"
        )
    _check_readable(path, "map file")
    return reader(path)


def save_grid(grid: OccupancyGrid, path: str | os.PathLike) -> None:
    """Write a grid as .npy (bool array) or Moving AI .map, atomically."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".npy":
        write_atomic(path, lambda tmp: _write_npy(tmp, grid.free))
    elif suffix == ".map":
        write_atomic(path, lambda tmp: tmp.write_bytes(format_movingai(grid).encode("ascii")))
    else:
        raise InputError(
            f"cannot save a grid as '{path}': supported suffixes are {', '.join(SAVE_SUFFIXES)}"
        )


def _check_readable(path: Path, what: str) -> None:
    """Raise InputError when `path` is missing or is not a regular file."""
    if not path.exists():
        raise InputError(f"{what} not found: {path}")
    if not path.is_file():
        raise InputError(f"cannot read {what} '{path}': not a regular file")


def _read_bytes(path: Path) -> bytes:
    """Read a file's bytes, turning OS errors into InputError naming the file."""
    try:
        return path.read_bytes()
    except OSError as exc:
        raise InputError(f"cannot read map file '{path}': {exc.strerror or exc}") from exc


def _grid(free: np.ndarray, path: Path, fmt: str, resolution: float | None = None,
          **extra: Any) -> OccupancyGrid:
    """Build the loaded grid with the standard name and meta."""
    meta = {"source": str(path), "format": fmt, **extra}
    return OccupancyGrid(free, resolution, path.stem, meta)


# --------------------------------------------------------------------------- .npy


def _load_npy(path: Path) -> OccupancyGrid:
    """Read a 2D .npy array; nonzero / True cells are free."""
    try:
        arr = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError) as exc:
        raise InputError(f"cannot read .npy file '{path}': {exc}") from exc
    if not isinstance(arr, np.ndarray):
        raise InputError(f"'{path}': expected a single array, found an .npz archive")
    if arr.dtype.kind not in "biuf":
        raise InputError(f"'{path}': array dtype {arr.dtype} is not bool, integer or float")
    if arr.ndim != 2 or arr.size == 0:
        raise InputError(f"'{path}': expected a non-empty 2D array, got shape {arr.shape}")
    if arr.dtype.kind == "f" and np.isnan(arr).any():
        raise InputError(f"'{path}': array contains NaN")
    return _grid(arr != 0, path, "npy")


def _write_npy(tmp: Path, free: np.ndarray) -> None:
    """Save through a file handle so numpy does not append '.npy' to the temp name."""
    with open(tmp, "wb") as fh:
        np.save(fh, np.asarray(free, dtype=bool), allow_pickle=False)


# --------------------------------------------------------------------------- Moving AI .map


def _load_movingai(path: Path) -> OccupancyGrid:
    """Read a Moving AI .map file (header, then H rows of W terrain characters)."""
    text = _read_bytes(path).decode("utf-8-sig", errors="replace")
    lines = [line.rstrip("\r") for line in text.split("\n")]
    map_type, height, width, first_row = _parse_movingai_header(lines, path)
    rows = _movingai_rows(lines, first_row, height, path)
    for i, row in enumerate(rows):
        _check_movingai_row(row, first_row + i + 1, i + 1, width, path)
    cells = np.frombuffer("".join(rows).encode("ascii"), dtype=np.uint8).reshape(height, width)
    free = np.isin(cells, np.frombuffer(b".GS", dtype=np.uint8))
    return _grid(free, path, "movingai", type=map_type)


def _parse_movingai_header(lines: list[str], path: Path) -> tuple[str, int, int, int]:
    """Parse `type`, `height`, `width` up to the `map` line; return them and the next index."""
    fields: dict[str, str] = {}
    last = len(lines)
    while last and not lines[last - 1].strip():
        last -= 1
    for idx, raw in enumerate(lines[:last]):
        lineno = idx + 1
        line = raw.strip()
        if line == "map":
            return _finish_movingai_header(fields, lineno, path) + (idx + 1,)
        key, value = (line.split(maxsplit=1) + ["", ""])[:2]
        if key not in ("type", "height", "width"):
            raise InputError(
                f"{path}: line {lineno}: expected a header line 'type', 'height', 'width' "
                f"or 'map', found {_excerpt(raw)}"
            )
        if key in fields:
            raise InputError(f"{path}: line {lineno}: duplicate '{key}' header line")
        if key == "type" and not value:
            raise InputError(f"{path}: line {lineno}: 'type' needs a value (e.g. 'type octile')")
        if key in ("height", "width") and not _is_positive_int(value):
            raise InputError(f"{path}: line {lineno}: '{key}' must be a positive integer")
        fields[key] = value
    raise InputError(f"{path}: line {max(last, 1)}: file ends before the 'map' line")


def _finish_movingai_header(fields: dict[str, str], lineno: int,
                            path: Path) -> tuple[str, int, int]:
    """Check that the header named every field before the `map` line."""
    for key in ("type", "height", "width"):
        if key not in fields:
            raise InputError(f"{path}: line {lineno}: header has no '{key}' line before 'map'")
    return fields["type"], int(fields["height"]), int(fields["width"])


def _is_positive_int(value: str) -> bool:
    """True for a plain ASCII decimal integer > 0."""
    return bool(_POSITIVE_INT.fullmatch(value)) and int(value) > 0


def _movingai_rows(lines: list[str], first: int, height: int, path: Path) -> list[str]:
    """The `height` map rows after the `map` line; only blank lines may follow them."""
    body = lines[first:]
    while body and not body[-1].strip():
        body.pop()
    if len(body) < height:
        raise InputError(f"{path}: expected {height} rows after 'map', found {len(body)}")
    if len(body) > height:
        raise InputError(
            f"{path}: line {first + height + 1}: more than the {height} rows declared by "
            f"'height' (found {len(body)})"
        )
    return [row.rstrip() for row in body]


def _check_movingai_row(row: str, lineno: int, rowno: int, width: int, path: Path) -> None:
    """Raise InputError when a map row has the wrong length or an unknown character."""
    if len(row) != width:
        raise InputError(
            f"{path}: line {lineno}: row {rowno} has {len(row)} characters, expected {width}"
        )
    if not MOVINGAI_TERRAIN.issuperset(row):
        col, ch = next((i, ch) for i, ch in enumerate(row) if ch not in MOVINGAI_TERRAIN)
        raise InputError(
            f"{path}: line {lineno}: unknown terrain character {ch!r} at column {col + 1}"
        )


def format_movingai(grid: OccupancyGrid) -> str:
    """Render a grid as Moving AI .map text (`.` free, `@` blocked, final newline)."""
    chars = np.where(grid.free, ord("."), ord("@")).astype(np.uint8)
    body = b"\n".join(row.tobytes() for row in chars).decode("ascii")
    return f"type octile\nheight {grid.height}\nwidth {grid.width}\nmap\n{body}\n"


def _excerpt(text: str, limit: int = 40) -> str:
    """A short repr of a line for error messages."""
    return repr(text if len(text) <= limit else text[:limit] + "...")


# --------------------------------------------------------------------------- images


def _load_image(path: Path) -> OccupancyGrid:
    """Read a PNG/PGM directly: channel mean 0-255, free iff >= 128 (dark = obstacle)."""
    grey, _alpha = _read_grey(path)
    return _grid(grey >= IMAGE_FREE_THRESHOLD, path, "image", threshold=IMAGE_FREE_THRESHOLD)


def _read_grey(path: Path) -> tuple[np.ndarray, np.ndarray | None]:
    """Decode an image into (mean of colour channels as float 0-255, alpha 0-255 or None)."""
    try:
        with Image.open(path) as img:
            img.load()
            return _to_grey(img)
    except FileNotFoundError as exc:
        raise InputError(f"image file not found: {path}") from exc
    except (OSError, ValueError, SyntaxError, Image.DecompressionBombError) as exc:
        raise InputError(f"cannot read image '{path}': {exc}") from exc


def _to_grey(img: Image.Image) -> tuple[np.ndarray, np.ndarray | None]:
    """Average the colour channels to grey (as map_server does) and split off any alpha."""
    if img.mode == "I" or img.mode.startswith("I;16"):
        grey = np.asarray(img, dtype=np.float64) * (255.0 / 65535.0)
        return grey, None
    if img.mode not in ("L", "LA", "RGB", "RGBA"):
        has_alpha = "A" in img.mode or "a" in img.mode or "transparency" in img.info
        img = img.convert("RGBA" if has_alpha else "RGB")
    arr = np.asarray(img, dtype=np.float64)
    if arr.ndim == 2:
        return arr, None
    if img.mode in ("LA", "RGBA"):
        return arr[..., :-1].mean(axis=2), arr[..., -1]
    return arr.mean(axis=2), None


# --------------------------------------------------------------------------- ROS YAML


def _load_ros_yaml(path: Path) -> OccupancyGrid:
    """Read a ROS map_server YAML and its image; unknown cells count as blocked."""
    doc = _read_yaml(path)
    params = _ros_params(doc, path)
    image = Path(params["image"])
    if not image.is_absolute():
        image = path.parent / image
    if not image.exists():
        raise InputError(f"image file not found: {image} (key 'image' in '{path}')")
    grey, alpha = _read_grey(image)
    free = ros_free_mask(grey, alpha, params["mode"], params["negate"],
                         params["occupied_thresh"], params["free_thresh"])
    return _grid(free, path, "ros", params["resolution"], image=str(image),
                 origin=params["origin"], negate=params["negate"], mode=params["mode"],
                 occupied_thresh=params["occupied_thresh"], free_thresh=params["free_thresh"])


def _read_yaml(path: Path) -> dict:
    """Parse a YAML file that must hold a mapping."""
    try:
        doc = yaml.safe_load(_read_bytes(path).decode("utf-8"))
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot parse YAML file '{path}': {exc}") from exc
    if not isinstance(doc, dict):
        raise InputError(f"'{path}': expected a YAML mapping with keys 'image', 'resolution', ...")
    return doc


def _ros_params(doc: dict, path: Path) -> dict[str, Any]:
    """Validate the map_server keys, filling the documented defaults."""
    image = _require(doc, "image", path)
    if not isinstance(image, str) or not image.strip():
        raise InputError(f"'{path}': key 'image' must be a non-empty file path")
    resolution = _number(_require(doc, "resolution", path), "resolution", path)
    if resolution <= 0:
        raise InputError(f"'{path}': key 'resolution' must be positive, got {resolution}")
    origin = _require(doc, "origin", path)
    if not isinstance(origin, list) or len(origin) != 3:
        raise InputError(f"'{path}': key 'origin' must be a list [x, y, yaw]")
    occ = _fraction(doc.get("occupied_thresh", 0.65), "occupied_thresh", path)
    free = _fraction(doc.get("free_thresh", 0.196), "free_thresh", path)
    if free > occ:
        raise InputError(f"'{path}': key 'free_thresh' ({free}) exceeds 'occupied_thresh' ({occ})")
    return {
        "image": image.strip(),
        "resolution": resolution,
        "origin": [_number(v, "origin", path) for v in origin],
        "negate": _negate(doc.get("negate", 0), path),
        "occupied_thresh": occ,
        "free_thresh": free,
        "mode": _mode(doc.get("mode", "trinary"), path),
    }


def _require(doc: dict, key: str, path: Path) -> Any:
    """The value of a required key, or InputError naming the file and key."""
    if key not in doc or doc[key] is None:
        raise InputError(f"'{path}': missing required key '{key}'")
    return doc[key]


def _number(value: Any, key: str, path: Path) -> float:
    """A finite real number (not a bool) for `key`."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise InputError(f"'{path}': key '{key}' must be a finite number, got {value!r}")
    return float(value)


def _fraction(value: Any, key: str, path: Path) -> float:
    """A number in [0, 1] for a threshold key."""
    number = _number(value, key, path)
    if not 0.0 <= number <= 1.0:
        raise InputError(f"'{path}': key '{key}' must be between 0 and 1, got {number}")
    return number


def _negate(value: Any, path: Path) -> bool:
    """`negate` as map_server accepts it: 0/1 (or a YAML boolean)."""
    if isinstance(value, bool) or (isinstance(value, int) and value in (0, 1)):
        return bool(value)
    raise InputError(f"'{path}': key 'negate' must be 0 or 1, got {value!r}")


def _mode(value: Any, path: Path) -> str:
    """`mode`: one of trinary, scale, raw."""
    if isinstance(value, str) and value.strip().lower() in ROS_MODES:
        return value.strip().lower()
    raise InputError(f"'{path}': key 'mode' must be one of {', '.join(ROS_MODES)}, got {value!r}")


def ros_free_mask(grey: np.ndarray, alpha: np.ndarray | None, mode: str, negate: bool,
                  occupied_thresh: float, free_thresh: float) -> np.ndarray:
    """Cells map_server would mark free (0); occupied and unknown cells are False."""
    if mode == "raw":
        return np.rint(grey) < 100.0 * free_thresh
    p = grey / 255.0 if negate else (255.0 - grey) / 255.0
    free = (p < free_thresh) & ~(p > occupied_thresh)  # occupied wins, as in map_server
    if mode == "scale" and alpha is not None:
        free &= alpha >= 255.0
    return free


# --------------------------------------------------------------------------- closures


def closures_path(map_path: str | os.PathLike) -> Path:
    """The closures sidecar of a map: `<map path without suffix>.closures.json`."""
    map_path = Path(map_path)
    return map_path.with_name(map_path.stem + ".closures.json")


def save_closures(closures: dict[str, np.ndarray], map_path: str | os.PathLike) -> None:
    """Write closure events as `{"event": [[r, c], ...]}` to the map's sidecar, atomically."""
    target = closures_path(map_path)
    entries = []
    for event, cells in closures.items():
        if not isinstance(event, str):
            raise InputError(f"closure event names must be strings, got {event!r}")
        arr = _closure_array(cells, event)
        entries.append(f"  {json.dumps(event)}: {json.dumps(arr.tolist())}")
    write_text_atomic(target, "{\n" + ",\n".join(entries) + "\n}\n" if entries else "{}\n")


def _closure_array(cells: Any, event: str) -> np.ndarray:
    """Check one event's cells for saving: a (k, 2) array of non-negative integers."""
    arr = np.asarray(cells)
    if arr.size == 0:
        return np.zeros((0, 2), dtype=np.int64)
    if arr.dtype.kind not in "iu" or arr.ndim != 2 or arr.shape[1] != 2 or (arr < 0).any():
        raise InputError(f"closure event {event!r}: cells must be a (k, 2) array of "
                         f"non-negative integers, got {arr.dtype} shape {arr.shape}")
    return arr.astype(np.int64)


def load_closures(map_path: str | os.PathLike,
                  shape: tuple[int, int] | None = None) -> dict[str, np.ndarray]:
    """Read the map's closures sidecar ({} when absent); cells are checked against `shape`."""
    sidecar = closures_path(map_path)
    if not sidecar.exists():
        return {}
    try:
        doc = json.loads(sidecar.read_text(encoding="utf-8"), object_pairs_hook=_unique_keys)
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise InputError(f"cannot read closures file '{sidecar}': {exc}") from exc
    if not isinstance(doc, dict):
        raise InputError(f"'{sidecar}': expected a JSON object {{\"event\": [[r, c], ...]}}")
    return {event: _closure_cells(cells, event, sidecar, shape) for event, cells in doc.items()}


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """JSON object hook that rejects duplicate event names."""
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise ValueError(f"duplicate event {key!r}")
        out[key] = value
    return out


def _closure_cells(cells: Any, event: str, sidecar: Path,
                   shape: tuple[int, int] | None) -> np.ndarray:
    """Validate one event's cell list into a (k, 2) int64 array."""
    where = f"'{sidecar}': event {event!r}"
    if not isinstance(cells, list):
        raise InputError(f"{where}: expected a list of [row, col] pairs")
    for i, cell in enumerate(cells):
        if not (isinstance(cell, list) and len(cell) == 2 and all(is_int(v) for v in cell)):
            raise InputError(f"{where}: cell {i} must be a [row, col] pair of integers, "
                             f"got {cell!r}")
        if cell[0] < 0 or cell[1] < 0 or (
            shape is not None and (cell[0] >= shape[0] or cell[1] >= shape[1])
        ):
            bounds = f"a {shape[0]}x{shape[1]} map" if shape is not None else "the map"
            raise InputError(f"{where}: cell {i} {cell} is outside {bounds}")
    return np.array(cells, dtype=np.int64).reshape(-1, 2)




_READERS: dict[str, Callable[[Path], OccupancyGrid]] = {
    ".npy": _load_npy,
    ".map": _load_movingai,
    ".yaml": _load_ros_yaml,
    ".yml": _load_ros_yaml,
    ".png": _load_image,
    ".pgm": _load_image,
}
