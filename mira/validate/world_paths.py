"""The paths file in the map frame (`mira plan --frame world --out`, `mira verify --frame
world`): ``{"frame": "world", "poses": [[x, y], ...], "legs": [[[x, y], ...], ...]}`` in metres.

Reading converts every pose and waypoint to the cell it falls in (`mira.grid.frame`), so the
validator checks the path through those cells' centres; a point off the map becomes a cell off
the grid, which the validator reports (an invalid path, as in the cells format), not bad input.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import numpy as np

from mira.errors import InputError
from mira.grid.frame import MapFrame, world_pairs, world_points
from mira.util.atomic import write_text_atomic
from mira.validate.paths_file import PathsFile, read_paths_document, read_paths_file

WORLD = "world"
_PAIR = re.compile(r"\[\s*(-?[0-9.eE+-]+),\s*(-?[0-9.eE+-]+)\s*\]")


def file_frame(path: str | os.PathLike) -> str | None:
    """The `frame` a paths file declares (None when it names none or cannot be read)."""
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return None
    frame = doc.get("frame") if isinstance(doc, dict) else None
    return frame if isinstance(frame, str) else None


def read_world_paths_file(path: str | os.PathLike, frame: MapFrame) -> PathsFile:
    """Parse a world-frame paths file into cells; InputError naming the file and field."""
    path = Path(path)
    doc = read_paths_document(path)
    if doc.get("frame", WORLD) != WORLD:
        raise InputError(f"{path}: says \"frame\": {json.dumps(doc['frame'])}, not \"world\" "
                         "(drop --frame world for a file in cells)")
    for key in ("poses", "legs"):
        if key not in doc:
            raise InputError(f"{path}: missing field '{key}'")
    poses = world_pairs(doc["poses"], f"{path}: 'poses'")
    if len(poses) < 2:
        raise InputError(f"{path}: 'poses' needs a deployment pose and at least one target")
    if not isinstance(doc["legs"], list):
        raise InputError(f"{path}: 'legs' must be a list of legs")
    legs = [frame.world_to_cells(world_pairs(leg, f"{path}: 'legs[{j}]'"))
            for j, leg in enumerate(doc["legs"])]
    return PathsFile(poses=frame.world_to_cells(poses), legs=legs)


def write_world_paths_file(path: str | os.PathLike, frame: MapFrame, poses: np.ndarray,
                           legs: list, **extra) -> None:
    """Write cell poses and legs as world points (cell centres, metres), atomically."""
    doc = {
        "frame": WORLD,
        "poses": world_points(frame.cells_to_world(poses)),
        "legs": [world_points(frame.cells_to_world(np.asarray(leg).reshape(-1, 2)))
                 for leg in legs],
        "map_frame": frame.to_dict(),
        **extra,
    }
    text = _PAIR.sub(r"[\1, \2]", json.dumps(doc, indent=1))       # one line per point
    write_text_atomic(path, text + "\n")


def read_paths_in_frame(path: str | os.PathLike, frame: MapFrame | None) -> PathsFile:
    """A paths file as cells: world points converted with `frame`, else the cells format (a
    file in the map frame read without one is refused, saying to pass --frame world)."""
    if frame is not None:
        return read_world_paths_file(path, frame)
    try:
        return read_paths_file(path)
    except InputError as exc:
        if file_frame(path) == WORLD:
            raise InputError(f"{path}: is in the map frame (\"frame\": \"world\", metres): "
                             "verify it with --frame world") from None
        raise exc
