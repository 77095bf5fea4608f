"""Our grid A* reproduces the published optimum of every line of every shipped `.scen` file.

The files print the optimum in one of two ways, and each line is compared, to 1e-6, with our
optimal path rendered the same way (`mira.grid.scenarios.published`):

- 8 fixed decimals (the MAPF files and the city single-agent files): our double-precision
  length itself is within 1e-6 of the file;
- 6 significant digits (the HOG single-agent files: dao, da2, mazes, random, rooms): HOG's
  map.h declares `ROOT_TWO = 1.414213562f`, a float literal, so its diagonals cost
  float32(sqrt 2) = 1.4142135381...; with that cost our path prints exactly the file's digits
  on every line, while the exact sqrt(2) length rounds differently on 52 of 16,698 lines (a
  path with 96 diagonals is 2.3e-6 shorter with HOG's cost, enough to flip the 6th digit).

One test per file. Every line is searched by the A* kernel in one batch per file (the search
state allocated once); the first lines of each file also through `astar`, the function the
planners call, which must agree step for step.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np
import pytest

from mira.grid.map_files import load_grid
from mira.grid.scenarios import check_scenario, published, read_scenario
from mira.planners.geometry.astar_grid import astar, astar_steps_batch

DATA = Path(__file__).resolve().parents[2] / "data" / "maps" / "movingai"
SCENARIOS = sorted(DATA.glob("*/*.scen"))
TOL = 1e-6
SPOT_CHECKS = 20


@functools.lru_cache(maxsize=2)
def _free(map_path: Path) -> np.ndarray:
    return np.ascontiguousarray(load_grid(map_path).free)


def _map_of(scen_path: Path) -> Path:
    stem = scen_path.name.removesuffix(".scen").removesuffix(".map")
    for suffix in ("-even-1", "-random-1"):
        stem = stem.removesuffix(suffix)
    return scen_path.parent / f"{stem}.map"


def test_every_shipped_scenario_file_is_checked():
    assert len(SCENARIOS) == 44
    assert sum(len(read_scenario(p).lines) for p in SCENARIOS) == 44_627


@pytest.mark.parametrize("scen_path", SCENARIOS, ids=lambda p: p.name)
def test_astar_reproduces_every_published_optimum(scen_path):
    map_path = _map_of(scen_path)
    scen = read_scenario(scen_path)
    free = _free(map_path)
    check_scenario(scen, free, map_path.name)
    starts = np.array([s.start for s in scen.lines], dtype=np.int64).reshape(-1, 2)
    goals = np.array([s.goal for s in scen.lines], dtype=np.int64).reshape(-1, 2)
    n_orth, n_diag = astar_steps_batch(free, starts, goals)
    for s, orth, diag in list(zip(scen.lines, n_orth, n_diag, strict=True))[:SPOT_CHECKS]:
        res = astar(free, s.start, s.goal)
        steps = np.abs(np.diff(res.cells, axis=0)).sum(axis=1)
        assert (int((steps == 1).sum()), int((steps == 2).sum())) == (orth, diag)
        assert res.length == orth + math.sqrt(2.0) * diag
    bad = []
    for s, orth, diag in zip(scen.lines, n_orth, n_diag, strict=True):
        assert orth >= 0, f"{scen_path.name} line {s.line}: no path"
        length = orth + math.sqrt(2.0) * diag
        fixed = len(s.optimum_text.partition(".")[2]) == 8
        if abs(published(int(orth), int(diag), s.optimum_text) - s.optimum) > TOL or (
                fixed and abs(length - s.optimum) > TOL):
            bad.append(f"line {s.line}: file {s.optimum_text}, ours {length!r}")
    assert not bad, f"{scen_path.name}: {len(bad)} line(s) differ: {'; '.join(bad[:5])}"
